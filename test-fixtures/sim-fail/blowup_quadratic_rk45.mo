// expect: error EX001 line=3 time=1 tol=1e-2 message=the state `x` grows without bound solver=rk45
model BlowupQuadraticRk45 "der(x) = x^2 on the explicit RK45 path"
  Real x(start = 1, fixed = true);
equation
  der(x) = x ^ 2;
  annotation(experiment(StopTime = 2));
end BlowupQuadraticRk45;
