// Initial equations that determine states through algebraics (MLS 8.6):
// the steady state vL = L der(i) = 0 gives i = V/R = 2 and y = 3 x = 6
// gives x = 2; z has no initial condition and starts at its start value
// (a warning). Closed forms: i = 2, x = 2 + 2 t, z = exp(-t).
model InitThroughAlgebraics
  parameter Real R = 2, L = 0.5, V = 4;
  Real z(start = 1);
  Real i;
  Real x;
  Real vL;
  Real y;
initial equation
  vL = 0;
  y = 6;
equation
  der(z) = -z;
  V = R*i + vL;
  vL = L*der(i);
  y = 3*x;
  der(x) = i;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end InitThroughAlgebraics;
