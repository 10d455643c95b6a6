model RoundingLevelCrossing
  "A zero crossing that is a cancellation, exactly 0 for every x: the sign
   its computed value takes is rounding (±1.7e-18 here), which changes at
   nearly every step. Inside the crossing's error bound no event is
   located (before session 19: 200 events within 1.9e-8 s, an error)."
  Real x(start = 0, fixed = true);
  Real s;
  Boolean off(start = false);
equation
  der(x) = 1;
  s = (x + 0.1) - 0.1 - x;
  off = s < 0;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end RoundingLevelCrossing;
