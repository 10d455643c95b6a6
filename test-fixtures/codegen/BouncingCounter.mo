// A ball dropped from 1 m that bounces with restitution e and counts its
// bounces: one `when` on the zero crossing of h (MLS 8.5) reinits v
// (MLS 8.3.6) and assigns the discretes `bounces` (Integer, pre(bounces)
// + 1) and `vImpact` (Real, the speed before the bounce: pre(v), MLS
// 3.7.5). Bounce k at t_k = t_1 (1 + 2 e + ... + 2 e^(k-1)), t_1 =
// sqrt(2 h0 / g), with impact speed e^(k-1) g t_1; four bounces before
// the stop time (the Zeno point is t_1 (1 + e) / (1 - e) = 4.06 s).
model BouncingCounter
  parameter Real e = 0.8 "coefficient of restitution";
  parameter Real g = 9.81 "gravity";
  Real h(start = 1, fixed = true) "height";
  Real v(start = 0, fixed = true) "velocity";
  discrete Integer bounces(start = 0) "bounces so far";
  discrete Real vImpact(start = 0) "speed at the last impact";
equation
  der(h) = v;
  der(v) = -g;
  when h < 0 then
    reinit(v, -e*pre(v));
    bounces = pre(bounces) + 1;
    vImpact = -pre(v);
  end when;
  annotation(experiment(StopTime = 2.5, Interval = 0.01));
end BouncingCounter;
