// An event clock whose condition holds at the initialization (MLS 16.3:
// it ticks when edge(condition) becomes true; pre(condition) is false at
// the initialization) ticks at the start time, as in the MAP-LIB result of
// Modelica.Clocked.Examples.Elementary.ClockSignals.LogicalSample; a
// when-equation on the same condition does not fire there (MLS 8.6: its
// pre value after the initialization is its value, true).
//
// Reference (exact): cos(2 pi time) > 0.5 holds on [0, 1/6) and becomes
// true again at t = 5/6. The clock ticks at 0 and 5/6: n = 1 on
// [0, 5/6), 2 after; s = time of the last tick. The when fires at 5/6 only:
// m = 0 before, 1 after.
model EventClockAtStart
  Real x(start = 0, fixed = true);
  Clock c = Clock(cos(2*3.141592653589793*time) > 0.5);
  Integer n(start = 0) "ticks of c";
  Real s(start = -1) "the time of the last tick";
  Integer m(start = 0, fixed = true) "firings of the when";
equation
  der(x) = 1;
  when c then
    n = previous(n) + 1;
  end when;
  s = sample(x, c);
  when cos(2*3.141592653589793*time) > 0.5 then
    m = pre(m) + 1;
  end when;
end EventClockAtStart;
