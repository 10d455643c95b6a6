// expect: error EX001 line=4 time=0.5 tol=1e-2 message=the state `z` grows without bound
model PoleOde "der(z) = 1/(x - 0.5): z grows without bound as x reaches 0.5"
  Real x(start = 0, fixed = true);
  Real z(start = 0, fixed = true);
equation
  der(x) = 1;
  der(z) = 1 / (x - 0.5);
  annotation(experiment(StopTime = 1, Interval = 0.03));
end PoleOde;
