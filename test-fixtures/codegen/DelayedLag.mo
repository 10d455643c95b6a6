// A delay of a fast first-order lag of a step (a time event at 0.5 s): the
// lag's value is continuous at the event, its derivative jumps from 0 to
// 1e6/s. Before 0.5 s the integrator takes long quiet steps; the history
// must not interpolate across the event instant. Exact: z = 0 for
// t < 0.8, z = 1 - exp(-(t - 0.8)/1e-6) after.
model DelayedLag
  Real y(start = 0, fixed = true);
  Real z;
equation
  der(y) = ((if time >= 0.5 then 1.0 else 0.0) - y) / 1e-6;
  z = delay(y, 0.3);
  annotation(experiment(StopTime = 1, Interval = 0.001));
end DelayedLag;
