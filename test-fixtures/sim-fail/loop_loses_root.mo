// expect: error EX001 line=3 time=1 tol=1e-2 message=solved implicitly: `y1`
model LoopLosesRoot "y1 + y2 = 2, y1*y2 = x: real roots only while x <= 1 (t <= 1)"
  Real y1(start = 2);
  Real y2(start = 0);
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
  y1 + y2 = 2;
  y1 * y2 = x;
  annotation(experiment(StopTime = 2));
end LoopLosesRoot;
