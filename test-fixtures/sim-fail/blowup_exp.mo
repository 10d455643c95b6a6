// expect: error EX001 line=3 time=1 tol=1e-2 message=the state `x` grows without bound
model BlowupExp "der(x) = exp(x), x(0) = 0: x = -log(1 - t) blows up at t = 1"
  Real x(start = 0, fixed = true);
equation
  der(x) = exp(x);
  annotation(experiment(StopTime = 2));
end BlowupExp;
