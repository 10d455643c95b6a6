// der of an expression (MLS 3.7.4) is the time derivative of the
// expression, by the chain rule: with x = exp(-t) and y = x^2 (an
// algebraic, so index reduction differentiates y = x^2),
// z = der(k*y - x + d) = -2 k exp(-2 t) + exp(-t) (the parameter k and the
// when-assigned d are constant between events), and
// w = der(sin(time)*y) = (cos(t) - 2 sin(t)) exp(-2 t).
model DerExpression
  parameter Real k = 2;
  Real x(start = 1, fixed = true);
  Real y;
  Real z;
  Real w;
  Real d(start = 3, fixed = true);
equation
  der(x) = -x;
  y = x^2;
  z = der(k*y - x + d);
  w = der(sin(time)*y);
  when time > 0.55 then
    d = 5;
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end DerExpression;
