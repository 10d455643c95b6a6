// MLS 8.6: at an event every equation holds at once, so a `when`
// condition reads the values the other when-equations give at that instant
// (causa simulate orders them by data flow). At t = 1 the sample sets
// d = 1, so c = (if time >= 1 then 1 else -1) - 2*d is -1 there and
// after; with d's old value c would be 1 and `when c > 0` would fire. It
// never does: n stays 0, c is -1 throughout. (Issue 7, session 20: the C
// core of embedded-c and the FMUs evaluates the conditions of one pass from
// the values before it and counts n = 1 at t = 1, as in
// Clocked.Examples.Elementary.ClockSignals.LogicalSample, where a
// rotational clock ticked at the pulse's time event.)
model WhenConditionAfterWhen
  discrete Real d(start = 0, fixed = true);
  Real c;
  Integer n(start = 0, fixed = true);
equation
  when sample(1, 10) then
    d = 1;
  end when;
  c = (if time >= 1 then 1 else -1) - 2*d;
  when c > 0 then
    n = pre(n) + 1;
  end when;
end WhenConditionAfterWhen;
