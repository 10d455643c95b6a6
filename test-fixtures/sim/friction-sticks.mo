model FrictionSticks "a mass sliding against Coulomb friction under a force smaller than the friction sticks when it stops (the stuck-mode logic of the MSL's PartialFriction: locked computed from pre(mode) and the start flags)"
  parameter Real m = 0.05;
  parameter Real F = 1 "driving force, below the friction force";
  parameter Real f0 = 2 "friction force";
  Real s(start = 0, fixed = true);
  Real v(start = 1, fixed = true);
  Real a;
  Real sa "force while stuck, acceleration offset while sliding";
  Real f "friction force";
  Boolean startForward;
  Boolean startBackward;
  Boolean locked;
  Integer mode(start = 3, fixed = true) "-1 backward, 0 stuck, 1 forward, 3 unknown";
equation
  der(s) = v;
  der(v) = a;
  m*a = F - f;
  startForward = pre(mode) == 0 and (sa > f0 or pre(startForward) and sa > f0) or initial() and v > 0;
  startBackward = pre(mode) == 0 and (sa < -f0 or pre(startBackward) and sa < -f0) or initial() and v < 0;
  locked = not (pre(mode) == 1 or startForward or pre(mode) == -1 or startBackward);
  a = if locked then 0 else if startForward then sa - f0 else if startBackward then sa + f0 else if pre(mode) == 1 then sa - f0 else if pre(mode) == -1 then sa + f0 else sa - sign(v)*f0;
  f = if locked then sa else if startForward then f0 else if startBackward then -f0 else if pre(mode) == 1 then f0 else if pre(mode) == -1 then -f0 else sign(v)*f0;
  mode = if (pre(mode) == 1 or startForward) and v > 0 then 1 else if (pre(mode) == -1 or startBackward) and v < 0 then -1 else 0;
end FrictionSticks;
