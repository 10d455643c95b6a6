// An algebraic loop that is not linear in its unknown: y = x - y^3 (the
// BLT leaves it implicit); ODE-only targets refuse it (EC002).
model AlgebraicLoop
  parameter Real k = 1;
  Real x(start = 1, fixed = true);
  Real y(start = 0.5);
equation
  der(x) = -k*y;
  y + y^3 = x;
end AlgebraicLoop;
