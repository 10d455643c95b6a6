// expect: error EX001 line=7 time=1 tol=0.05 message=the variable `y` is not finite: log of -
model LogDomain "log of a state that reaches zero at t = 1"
  Real x(start = 1, fixed = true);
  Real y;
equation
  der(x) = -1;
  y = log(x);
  annotation(experiment(StopTime = 2));
end LogDomain;
