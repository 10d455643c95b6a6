// A ball dropped from 1 m that bounces with restitution e (MLS 8.3.6
// reinit): targets without events refuse it (EC001).
model BouncingBall
  parameter Real e = 0.8 "coefficient of restitution";
  parameter Real g = 9.81 "gravity";
  Real h(start = 1, fixed = true) "height";
  Real v(start = 0, fixed = true) "velocity";
equation
  der(h) = v;
  der(v) = -g;
  when h < 0 then
    reinit(v, -e*pre(v));
  end when;
end BouncingBall;
