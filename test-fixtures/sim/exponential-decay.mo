// der(x) = -k x with x(0) = 1: x(t) = exp(-k t).
model ExponentialDecay
  parameter Real k = 2;
  Real x(start = 1, fixed = true);
equation
  der(x) = -k*x;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end ExponentialDecay;
