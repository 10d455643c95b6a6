// Discrete equations and when-equations hold together at an event (MLS
// 8.6): when `enable` becomes true at t = 0.5, the when sets tStart = 0.5
// and `fire`, read in the same event iteration, sees that new tStart, so
// it becomes true at t = 0.75, not at 0.5 (with the old tStart = 0).
model WhenDiscreteOrder
  Boolean enable = time >= 0.5;
  discrete Real tStart(start = 0, fixed = true);
  Boolean fire;
  Integer count(start = 0, fixed = true);
equation
  when enable then
    tStart = time;
  end when;
  fire = enable and time >= tStart + 0.25;
  when fire then
    count = pre(count) + 1;
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end WhenDiscreteOrder;
