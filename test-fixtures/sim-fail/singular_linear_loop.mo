// expect: error EX001 line=8 time=0 tol=1e-9 message=singular
// gap: a singular linear loop fails in the LU solve without variable, line or time
model SingularLinearLoop "a linear loop whose matrix is singular (no solution)"
  Real y;
  Real z;
  Real x(start = 0, fixed = true);
equation
  y + z = 1;
  2 * y + 2 * z = 3;
  der(x) = y;
end SingularLinearLoop;
