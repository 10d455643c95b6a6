// sample(start, interval) as time events (MLS 16.5.1): at every instant
// k Ts the `when` samples x into xs (held in between) and counts the
// instants in n (k = 0 included, the first event after the
// initialization); y integrates the held xs; vs holds pre(v) of the
// algebraic v (its value before the event, MLS 3.7.5). Targets without the
// feature `sample` refuse it (EC001).
model SampledHold
  parameter Real Ts = 0.1;
  Real x(start = 0, fixed = true);
  Real y(start = 0, fixed = true);
  discrete Real xs(start = -1);
  discrete Integer n(start = 0);
  Real v;
  discrete Real vs(start = 0);
equation
  v = 2*x;
  der(x) = 1;
  der(y) = xs;
  when sample(0, Ts) then
    xs = x;
    n = pre(n) + 1;
    vs = pre(v);
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.025));
end SampledHold;
