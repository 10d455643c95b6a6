// A mass on a spring: m der(v) = -c x, x(0) = 1, v(0) = 0, so
// x = cos(w t), v = -w sin(w t) with w = sqrt(c/m) = 2.
model HarmonicOscillator
  parameter Real m = 0.5 "mass";
  parameter Real c = 2 "spring constant";
  Real x(start = 1, fixed = true) "position";
  Real v(start = 0, fixed = true) "velocity";
  Real f "spring force";
equation
  der(x) = v;
  m*der(v) = f;
  f = -c*x;
end HarmonicOscillator;
