// A relaxation oscillator (MSL OpAmps.Multivibrator's circuit): the
// capacitor voltage x charges towards the op-amp's output through RC = 1;
// the output is V0 (p - x) limited to +-15 V by noEvent, with the
// positive feedback p = out/2. The saturated branch out = 15 exists while
// x < 7.5 - 15/V0 = th: there it ends (a fold), and the solution jumps to
// out = -15, at fixed x. Analytically x = 15 (1 - exp(-t)) up to
// t1 = -ln(1 - th/15), then x = -15 + (th + 15) exp(-(t - t1)) down to -th
// at t2 = t1 + ln((15 + th)/(15 - th)), then towards 15 again.
model FoldRelaxation
  parameter Real V0 = 15000;
  Real x(start = 0, fixed = true);
  Real p(start = 7.5);
  Real out;
equation
  der(x) = out - x;
  p = out/2;
  out = noEvent(if V0*(p - x) > 15 then 15 else if V0*(p - x) < -15 then -15 else V0*(p - x));
  annotation(experiment(StopTime = 3, Interval = 0.1));
end FoldRelaxation;
