// expect: error EX001 line=10 time=0 tol=1e-12 message=does not hold at the solution
model InitInconsistent "y = 2 gives x = 1 (y = 2 x) and 3 x = 6 asks for x = 2: over-determined and inconsistent"
  Real x;
  Real y;
equation
  der(x) = -x;
  y = 2*x;
initial equation
  y = 2;
  3*x = 6;
end InitInconsistent;
