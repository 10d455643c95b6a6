// expect: error EX001 line=8 time=0 tol=1e-9 message=x
// gap: the initialization failure has line and time but does not name x
model InitNoRoot "the initial equation x^2 = -1 has no real solution"
  Real x(start = 1);
equation
  der(x) = -x;
initial equation
  x * x = -1;
end InitNoRoot;
