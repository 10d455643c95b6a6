// expect: ok line=6 time=1 tol=1e-9 message=x above 0.5
model AssertWarning "an assert of level warning reports once and the run goes on to the stop time"
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
  assert(x < 0.5, "x above 0.5", AssertionLevel.warning);
  annotation(experiment(StopTime = 1));
end AssertWarning;
