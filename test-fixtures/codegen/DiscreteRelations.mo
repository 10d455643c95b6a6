// The onnx target's discretes and relations (issue 7, session 20): the
// right-hand side at a point reads a Boolean and an Integer discrete (the
// input d, held between events) and event-generating relations, evaluated
// at the point (MLS 3.5, 3.7, 3.8.4, 8.5). `w` switches on the discretes,
// der(x) on a relation of the states.
model DiscreteRelations
  parameter Real k = 2;
  parameter Real c = 0.5;
  Real x(start = 1, fixed = true);
  Real y(start = -0.5, fixed = true);
  Real w;
  Boolean on(start = true);
  discrete Integer mode(start = 1);
equation
  on = x > y;
  w = if on and mode >= 1 then x * mode else if not on or y < 0 then -y else 0;
  der(x) = -k * w + (if x > c then 1 else 0);
  der(y) = mode * x - (if y <= 0 and not on then 2 * y else y) + (if mode == 2 then 1 else 0);
  when x < 0.2 then
    mode = pre(mode) + 1;
  end when;
  annotation(experiment(StopTime = 2));
end DiscreteRelations;
