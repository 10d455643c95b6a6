// A sampled-data PI controller (MLS 16.5.1 `sample`, 3.7.5 `pre`): at
// every instant k Ts (k = 0 first) the `when` reads the plant output y,
// integrates the error into I and holds the saturated control u until the
// next instant; `saturated` (Boolean) says the limit was hit, the output
// `n` (Integer) counts the instants. The continuous plant reads the held
// u: a sampled-data loop whose discretes are Real, Integer and Boolean.
// Targets without the features `sample` and `discrete` refuse it (EC001).
model SampledPI
  parameter Real Ts = 0.1 "sampling period";
  parameter Real Kp = 2 "proportional gain";
  parameter Real Ki = 1.5 "integral gain";
  parameter Real r = 1 "set point";
  parameter Real umax = 1.5 "actuator limit";
  Real y(start = 0, fixed = true) "plant output";
  discrete Real e(start = 0) "sampled error";
  discrete Real I(start = 0) "integral of the error";
  discrete Real u(start = 0) "held control";
  discrete Boolean saturated(start = false);
  output Integer n(start = 0) "sample instants so far";
equation
  der(y) = u - y;
  when sample(0, Ts) then
    e = r - y;
    I = pre(I) + Ts*e;
    u = min(umax, Kp*e + Ki*I);
    saturated = Kp*e + Ki*I > umax;
    n = pre(n) + 1;
  end when;
  annotation(experiment(StopTime = 3, Interval = 0.01));
end SampledPI;
