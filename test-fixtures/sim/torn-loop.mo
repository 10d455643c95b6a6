model TornLoop "An algebraic loop torn to one iteration variable (a): c and b are computed from it in order, a = 2 b + x is its residual (a - 2 sin(a) = 4 + x)"
  Real x(start = 1, fixed = true);
  Real a(start = 5);
  Real b;
  Real c;
equation
  a = 2*b + x;
  b = c - 1;
  c = sin(a) + 3;
  der(x) = -x;
end TornLoop;
