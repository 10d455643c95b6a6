// delay (MLS 3.7.4.1) of a signal that changes only at events: u steps
// by 1 at 0.1, 0.35, 0.6, 0.85 (sample), so y = delay(u, 0.1) steps at
// 0.2, 0.45, 0.7, 0.95, each a time event: the discrete k = integer(y)
// changes exactly there, and x = integral of y is the sum of the ramps
// max(0, t - s) over those instants s.
model DelayDiscrete
  discrete Real u(start = 0, fixed = true);
  Real y = delay(u, 0.1);
  Integer k = integer(delay(u, 0.1));
  Real x(start = 0, fixed = true);
equation
  when sample(0.1, 0.25) then
    u = pre(u) + 1;
  end when;
  der(x) = y;
  annotation(experiment(StopTime = 1, Interval = 0.05));
end DelayDiscrete;
