// A delay of a fast first-order lag of a step (a time event at 0.5 s): the
// lag's value is continuous at the event, its derivative jumps from 0 to
// 1e6/s. Before 0.5 s the integrator takes long quiet steps; the history
// must not interpolate across the event instant. Exact: z = 0 for
// t < 0.8, z = 1 - exp(-(t - 0.8)/1e-6) after.
// OPEN (session 21): causa simulate and the js module both swing z to
// about -8400 / -5.4e4 in [0.76, 0.8): the history's cubic (causa-sim
// delay.rs, js _delay) takes the first rising point after the event
// instant, which is recorded once (its value did not change). Holding
// the instant twice fixes this but, with the history recorded only at
// accepted steps, costs the smooth case accuracy (test_js's Delays: x
// 1e-5 -> 3e-4 from its closed form); the fix needs both rules: no point
// across an event instant and a history dense enough between steps.
model DelayedLag
  Real y(start = 0, fixed = true);
  Real z;
equation
  der(y) = ((if time >= 0.5 then 1.0 else 0.0) - y) / 1e-6;
  z = delay(y, 0.3);
  annotation(experiment(StopTime = 1, Interval = 0.001));
end DelayedLag;
