// expect: error EX001 line=5 time=0.5 tol=1e-2 message=events accumulate (Zeno behaviour or chattering)
model Chattering "der(x) = if x > 0 then -1 else 1: a sliding mode at x = 0 from t = 0.5"
  Real x(start = 0.5, fixed = true);
equation
  der(x) = if x > 0 then -1 else 1;
end Chattering;
