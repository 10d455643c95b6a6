// expect: error EX001 line=3 time=1 tol=1e-2 message=the state `x` grows without bound
model BlowupQuadratic "der(x) = x^2, x(0) = 1: x = 1/(1 - t) blows up at t = 1"
  Real x(start = 1, fixed = true);
equation
  der(x) = x ^ 2;
  annotation(experiment(StopTime = 2));
end BlowupQuadratic;
