// expect: error EX001 line=7 time=1 tol=1e-3 message=sqrt solver=rk45
model SqrtDomainRk45 "sqrt of a state that crosses zero, on the explicit RK45 path"
  Real x(start = 1, fixed = true);
  Real z(start = 0, fixed = true);
equation
  der(x) = -1;
  der(z) = sqrt(x);
  annotation(experiment(StopTime = 2));
end SqrtDomainRk45;
