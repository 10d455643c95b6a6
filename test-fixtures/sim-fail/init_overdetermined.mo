// expect: error EX001 line=7 time=0 tol=1e-12 message=does not hold at the solution
model InitOverdetermined "x is fixed at 0 and an initial equation asks for 1"
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
initial equation
  x = 1;
end InitOverdetermined;
