// expect: error EX001 line=3 time=0 tol=1e-9 message=solved implicitly: `y`
model SingularLinearLoop "a linear loop whose matrix is singular (no solution)"
  Real y;
  Real z;
  Real x(start = 0, fixed = true);
equation
  y + z = 1;
  2 * y + 2 * z = 3;
  der(x) = y;
end SingularLinearLoop;
