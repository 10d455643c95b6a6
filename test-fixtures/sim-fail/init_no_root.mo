// expect: error EX001 line=7 time=0 tol=1e-9 message=the free states: `x`
model InitNoRoot "the initial equation x^2 = -1 has no real solution"
  Real x(start = 1);
equation
  der(x) = -x;
initial equation
  x * x = -1;
end InitNoRoot;
