// An ideal switch (the MSL's `s` parametrization) closing at a time event,
// with a discrete that reads its current at the event: the switch current
// solved implicitly must follow the new mode within the event instant
// (MLS 8.6), so `count` counts at t = 0.5 and the right limit there holds
// the closed switch's current.
model SwitchModeAtEvent
  parameter Real V = 10;
  parameter Real R = 2;
  parameter Real Ron = 1e-5;
  parameter Real Goff = 1e-5;
  Real i "switch current";
  Real v "switch voltage";
  Real s(start = 0);
  Real x(start = 0, fixed = true);
  Boolean off = time < 0.5;
  Integer count(start = 0, fixed = true);
equation
  V = R*i + v;
  v = s*(if off then 1 else Ron);
  i = s*(if off then Goff else 1);
  when i > 1 then
    count = pre(count) + 1;
  end when;
  der(x) = i;
end SwitchModeAtEvent;
