// expect: error EX001 line=7 time=0.5 tol=0.05 message=the variable `y` is not finite: pow of -
model PowerDomain "a fractional power of a negative base"
  Real x(start = 1, fixed = true);
  Real y;
equation
  der(x) = -1;
  y = (x - 0.5) ^ 1.5;
end PowerDomain;
