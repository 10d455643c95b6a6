// expect: error EX001 line=3 time=0.5 tol=1e-2 message=solved implicitly: `y`
model SingularJacobianLater "the loop's Jacobian 2y vanishes where the root y = sqrt(0.5 - t) meets zero"
  Real y(start = 1);
  Real x(start = 0, fixed = true);
equation
  y * y = 0.5 - time;
  der(x) = y;
end SingularJacobianLater;
