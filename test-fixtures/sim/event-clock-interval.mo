// An event clock (MLS 16.3): Clock(condition, startInterval) ticks when
// sin(10 pi time) > 0.5 becomes true, at t_k = 1/60 + k/5. interval()
// (MLS 16.4) is startInterval = 0.05 at the first tick and the time since
// the previous tick (0.2) after it; firstTick() is true at the first tick
// only. The tick's own update of the clock's last tick time and first-tick
// flag happens at the same instant: both are read as their values before
// it (interval() was 0 and firstTick() false at every tick).
//
// Reference (exact): on [t_k, t_{k+1}) s = t_k, iv = 0.05 for k = 0 and
// 0.2 after, ft = (k = 0); before t_0 the start values 0, 0, false.
model EventClockInterval
  Real x(start = 0, fixed = true);
  Clock c = Clock(sin(10*3.141592653589793*time) > 0.5, 0.05);
  Real s(start = 0) "the time of the last tick";
  Real iv(start = 0) "interval() at the last tick";
  Boolean ft(start = false) "firstTick() at the last tick";
equation
  der(x) = 1;
  s = sample(x, c);
  iv = interval(s);
  ft = firstTick(s);
end EventClockInterval;
