// Two state events the location must place exactly. `time > 0` is false
// at the start (its crossing function is exactly 0 there, MLS 8.5) and
// true at once after it, as is `x > 0`: the event is right after t = 0, at
// a time the step's scale resolves, not a subnormal time (4.6e-313 s in
// an MSL thyristor bridge, which a consumer may flush to 0). The pulse's
// `time >= pre(tp) + 0.25` (as Modelica.Blocks.Sources.Pulse) is true from
// the output points 0.25, 0.5, 0.75 on (binary fractions: exact times):
// its event rows are at those points, none apart (located within a fixed
// tolerance, they were up to 1e-13 s after them).
//
// Reference (exact): x = time; n = 1 after the start; tp = 0.25·k, k the
// pulses so far (k = floor(time / 0.25)).
model StartCrossing
  Real x(start = 0, fixed = true);
  Integer n(start = 0, fixed = true);
  discrete Real tp(start = 0, fixed = true);
  Integer k(start = 0, fixed = true);
equation
  der(x) = if time > 0 then 1 else 0;
  when x > 0 then
    n = pre(n) + 1;
  end when;
  when time >= pre(tp) + 0.25 then
    tp = time;
    k = pre(k) + 1;
  end when;
end StartCrossing;
