// der of algebraic variables in initial equations (MLS 8.6): w = 2 i is
// computed from the state i, so der(w) = 2 der(i) = 0 is the steady state
// i = V/R = 2; a and b are an algebraic loop (a = 2 b, a + s b = i2, with
// the state s = 1 + t/2), so der(a) comes from the loop differentiated:
// a = 2 i2/(2 + s) and der(a) = 0 give der(i2) = i2 der(s)/(2 + s) =
// i2/6 at the start, so i2(0) = 8/(4 + 1/6) = 1.92 and
// i2 = 2 - 0.08 exp(-4 t).
model InitDerAlgebraic
  parameter Real R = 2, L = 0.5, V = 4;
  Real i;
  Real w = 2*i;
  Real i2;
  Real s(start = 1, fixed = true);
  Real a;
  Real b;
initial equation
  der(w) = 0;
  der(a) = 0;
equation
  L*der(i) = V - R*i;
  L*der(i2) = V - R*i2;
  der(s) = 0.5;
  a = 2*b;
  a + s*b = i2;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end InitDerAlgebraic;
