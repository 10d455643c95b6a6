// Coulomb friction in the style of MSL's PartialFriction: a unit mass,
// pushed by F = 2 t against the friction force f0 = 1, sticks until
// t = 0.5 and then slides with a = F - f0 from v = 0. The sliding mode is
// entered when v leaves 0 upwards: `v > 0` is false at the event where
// sliding starts (v = 0 exactly) and becomes true right after, which is an
// event (MLS 8.5) even though the crossing sat at zero.
// For t >= 0.5: v = (t - 0.5)^2, x = (t - 0.5)^3 / 3, mode = 1.
model StickSlipMode
  parameter Real m = 1;
  parameter Real f0 = 1 "friction force";
  Real x(start = 0, fixed = true);
  Real v(start = 0, fixed = true);
  Real a;
  Real sa "path parameter: the force the friction must take while stuck";
  Real f "friction force";
  Real F = 2 * time;
  Boolean startForward(start = false, fixed = true);
  Boolean locked(start = false);
  Integer mode(start = 0, fixed = true) "0: stuck, 1: sliding forward";
equation
  der(x) = v;
  der(v) = a;
  m * a = F - f;
  startForward = pre(mode) == 0 and sa > f0;
  locked = not (pre(mode) == 1 or startForward);
  a = if locked then 0 else sa - f0;
  f = if locked then sa else f0;
  mode = if (pre(mode) == 1 or startForward) and v > 0 then 1 else 0;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end StickSlipMode;
