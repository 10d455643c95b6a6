// expect: error EX001 line=7 time=0.5 tol=1e-6 message=the variable `y` is not finite: div of 1 and 0
model DivZeroTime "1/(time - 0.5) is infinite on the output point t = 0.5"
  Real x(start = 0, fixed = true);
  Real y;
equation
  der(x) = 1;
  y = 1 / (time - 0.5);
  annotation(experiment(StopTime = 1, Interval = 0.1));
end DivZeroTime;
