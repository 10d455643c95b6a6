model Annotations "MSL-style layouts must survive"
  parameter Real k=1 "Gain"
    annotation(Evaluate=true, Dialog(group="Parameters"));
  Modelica.Blocks.Interfaces.RealInput u "Input" annotation(Placement(
    transformation(
      extent={{-20,-20},{20,20}},
      rotation=90,
      origin={60,-120})));
  constant Real P[3] = {0.0834305892146531832907,
                        -0.338165134459360935041,
                        -0.0509990735146777432841};
  parameter Real A[2, 2] = [1, 2;
                            3, 4];
equation
  connect(u, y) annotation (Line(points={{-120,0},{-60,0}},
        color={0,0,127}));
  annotation (
    Documentation(info="<html>
<p>Text that must not move:
   indented inside the string.</p>
</html>", revisions="<html>
<ul><li>first</li></ul>
</html>"),
    Icon(coordinateSystem(preserveAspectRatio=true,
      extent={{-100,-100},{100,100}}), graphics={
        Rectangle(extent={{-100,100},{100,-100}}, lineColor={0,0,127}),
        Text(
          extent={{-150,150},{150,110}},
          textString="%name")}));
end Annotations;
