// expect: error EX001 line=7 time=0.5 tol=0.05 message=the variable `y` is not finite: sqrt of -
model SqrtDomainAlgebraic "an algebraic sqrt whose argument turns negative at t = 0.5"
  Real x(start = 1, fixed = true);
  Real y;
equation
  der(x) = -1;
  y = sqrt(x - 0.5);
end SqrtDomainAlgebraic;
