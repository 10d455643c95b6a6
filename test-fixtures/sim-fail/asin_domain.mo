// expect: error EX001 line=7 time=1 tol=0.05 message=the variable `y` is not finite: asin of 1.
model AsinDomain "asin of a signal that leaves [-1, 1] at t = 1"
  Real x(start = 0, fixed = true);
  Real y;
equation
  der(x) = 1;
  y = asin(x);
  annotation(experiment(StopTime = 2));
end AsinDomain;
