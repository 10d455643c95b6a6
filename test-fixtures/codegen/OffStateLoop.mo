// An ideal switch's off state, as the MSL's ideal thyristors: a current of
// 1e4 A through an off-state conductance of 1e-6 S gives a node voltage v
// near 1e10 V from an equation not linear in v (the BLT leaves it
// implicit). At its root the residual is at the rounding of the 1e4 A
// terms (1e-12) and the next Newton step, that divided by the 1e-6 S of
// the row, some 1e-6 V: both far above absolute tests of 1e-14 and 1e-9,
// and 1e-16 of v.
model OffStateLoop
  parameter Real Goff = 1e-6 "off-state conductance";
  Real x(start = 1, fixed = true);
  Real v(start = 0);
equation
  1e4 * (1 + x) + 3.7e3 * sin(x) = Goff * v * (2 + tanh(v / 1e9));
  der(x) = -1e-10 * v - 0.1 * x;
end OffStateLoop;
