// An algebraic loop in which one unknown's coefficient is zero to
// rounding: a winding in quadrature, `nre = n cos(pi/2)` (6e-17 n). With
// vre + x = t, vre = nre j, vim = nim j and t = vre + 2 vim, the loop has
// vim = x/2 and j = x/(2 nim), so der(x) = -j = -x/2: x = exp(-t/2).
// Tearing must give j from the `nim` equation, never divide by `nre`.
model QuadratureTearing
  parameter Real n = 1;
  parameter Real orientation = 3.141592653589793/2;
  parameter Real nre = n*cos(orientation);
  parameter Real nim = n*sin(orientation);
  Real x(start = 1, fixed = true);
  Real vre;
  Real vim;
  Real j;
  Real t;
equation
  der(x) = -j;
  vre = t - x;
  vre = nre*j;
  vim = nim*j;
  t = vre + 2*vim;
end QuadratureTearing;
