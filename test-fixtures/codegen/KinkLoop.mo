// An algebraic loop through the magnitude of a vector (as SMEE_LoadDump's
// RMS sensor in its voltage controller's loop): at rest the start values
// solve it, and its Jacobian there is not finite (d sqrt(u)/du at u = 0,
// times 0). The sympy and jax Newton iterations took that NaN step from
// the root (der(x) NaN where native gives 1).
model KinkLoop
  parameter Real k = 0.1;
  Real x(start = 0, fixed = true);
  Real a(start = 0);
  Real b(start = 0);
  Real m(start = 0) "the magnitude of (a, b)";
equation
  a + k * m = x;
  b - k * m = 2 * x;
  m = sqrt(a ^ 2 + b ^ 2);
  der(x) = 1 - x - m;
end KinkLoop;
