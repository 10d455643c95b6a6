// expect: error EX001 line=6 time=0.5 tol=1e-2 message=x > 0
// gap: the event storm is reported as "more than 100000 events" without the relation or its line
model Chattering "der(x) = if x > 0 then -1 else 1: a sliding mode at x = 0 from t = 0.5"
  Real x(start = 0.5, fixed = true);
equation
  der(x) = if x > 0 then -1 else 1;
end Chattering;
