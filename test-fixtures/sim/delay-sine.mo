// delay (MLS 3.7.4.1) of a time signal and of a state: with T = 0.3,
// y(t) = sin(2 pi (t - T)) for t > T and sin(0) = 0 before; x = integral
// of y: 0 for t <= T, (1 - cos(2 pi (t - T)))/(2 pi) after; w = x(t - T)
// (x(0) = 0 before 2 T).
model DelaySine
  constant Real pi = 3.141592653589793;
  parameter Real T = 0.3;
  Real u = sin(2*pi*time);
  Real y = delay(u, T);
  Real x(start = 0, fixed = true);
  Real w = delay(x, T, 0.5);
equation
  der(x) = y;
  annotation(experiment(StopTime = 2, Interval = 0.1));
end DelaySine;
