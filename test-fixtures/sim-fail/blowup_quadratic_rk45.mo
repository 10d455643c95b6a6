// expect: error EX001 line=6 time=1 tol=1e-2 message=x solver=rk45
// gap: a blow-up is reported as RK45's "step size too small" without the state or its equation
model BlowupQuadraticRk45 "der(x) = x^2 on the explicit RK45 path"
  Real x(start = 1, fixed = true);
equation
  der(x) = x ^ 2;
  annotation(experiment(StopTime = 2));
end BlowupQuadraticRk45;
