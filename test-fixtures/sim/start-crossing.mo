// A relation that changes right after the start: `time > 0` is false at
// t = 0 (its crossing function is exactly 0 there, MLS 8.5), true at once
// after it. The event is at t0+ and must be located at a time the
// tolerance distinguishes from the start, not 2e-308 s (or a subnormal
// time, which a consumer may flush to 0).
model StartCrossing
  Real x(start = 0, fixed = true);
  Integer n(start = 0, fixed = true);
equation
  der(x) = if time > 0 then 1 else 0;
  when x > 0 then
    n = pre(n) + 1;
  end when;
end StartCrossing;
