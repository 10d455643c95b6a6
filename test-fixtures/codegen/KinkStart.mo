// An algebraic loop whose start values sit at a kink but do not solve it
// (as SMEE_LoadDump's RMS sensor in its voltage controller's loop at rest,
// before the excitation): at m = 0, a = b = 0 and the Jacobian of
// sqrt(a^2 + b^2) is inf * 0, NaN. CasADi's rootfinder stopped there and
// the loop was reported unsolved (earlier, a wrong der(x)); the solution
// is m = 0.2 / (1 - sqrt((x + c)^2 + x^2)).
model KinkStart
  parameter Real c = 0.5;
  Real x(start = 0, fixed = true);
  Real a(start = 0);
  Real b(start = 0);
  Real m(start = 0);
equation
  a = m * (x + c);
  b = m * x;
  m = sqrt(a ^ 2 + b ^ 2) + 0.2;
  der(x) = 1 - x - m;
end KinkStart;
