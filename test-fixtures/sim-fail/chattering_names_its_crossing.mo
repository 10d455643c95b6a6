// expect: error EX001 line=8 time=0.5 tol=1e-2 message=events accumulate (Zeno behaviour or chattering)
model ChatteringNamesItsCrossing "a sliding mode at x = 0 from t = 0.5, beside a relation that sits at zero"
  Real x(start = 0.5, fixed = true);
  Real fn = if time < 10 then 0 else 1;
  Boolean free;
equation
  free = fn <= 0;
  der(x) = if x > 0 then -1 else 1;
end ChatteringNamesItsCrossing;
