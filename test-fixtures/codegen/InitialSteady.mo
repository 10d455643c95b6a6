// A steady-state initial equation (MLS 8.6): der(x) = 0 at the start
// determines x (x is not fixed), y starts at its fixed start. Solution:
// x(t) = a/(k - 1) e^-t + (x0 - a/(k - 1)) e^-kt with x0 = a/k.
model InitialSteady
  parameter Real k = 2;
  parameter Real a = 1;
  Real x(start = 0.3);
  Real y(start = 1, fixed = true);
initial equation
  der(x) = 0;
equation
  der(x) = a*y - k*x;
  der(y) = -y;
end InitialSteady;
