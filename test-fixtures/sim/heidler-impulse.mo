// A Heidler lightning impulse (MSL Analog.Sources.LightningImpulse, m = 5):
// its five time parameters and amplitude are computed at initialization
// (fixed = false, MLS 8.6) from five nonlinear initial equations, times
// of 1e-5 s: Newton's difference increments must follow the start values'
// scale, not a default nominal 1. y = der(v) makes index reduction
// differentiate the source's equation: the computed parameters are
// constant (their derivatives 0), not dummy states to solve from it.
// The expected values are those of the equations' root (Newton to a
// residual of 1e-14, double precision), v and y evaluated from it.
model HeidlerImpulse
  parameter Real T1 = 10e-6;
  parameter Real T2 = 350e-6;
  parameter Integer m = 5;
  parameter Real startTime = 10e-6;
  parameter Real eta(fixed = false, start = 1);
  parameter Real T(fixed = false, start = T1*(m*T2/T1)^(1/(m + 1)));
  parameter Real T10(fixed = false, start = 0.1*T1*(m*T2/T1)^(1/(m + 1)));
  parameter Real tau1(fixed = false, start = T1);
  parameter Real tau2(fixed = false, start = T2);
  Real v;
  Real y;
initial equation
  tau2/T*m = 1 + (T/tau1)^m;
  eta = (T/tau1)^m/(1 + (T/tau1)^m)*exp(-T/tau2);
  0.1*eta = (T10/tau1)^m/(1 + (T10/tau1)^m)*exp(-T10/tau2);
  0.9*eta = ((T10 + 0.8*T1)/tau1)^m/(1 + ((T10 + 0.8*T1)/tau1)^m)*exp(-(T10 + 0.8*T1)/tau2);
  0.5*eta = ((T10 - 0.1*T1 + T2)/tau1)^m/(1 + ((T10 - 0.1*T1 + T2)/tau1)^m)*exp(-(T10 - 0.1*T1 + T2)/tau2);
equation
  v = if time < startTime then 0 else 1/eta*((time - startTime)/tau1)^m/(1 + ((time - startTime)/tau1)^m)*exp(-(time - startTime)/tau2);
  y = der(v);
  annotation(experiment(StopTime = 1e-4, Interval = 1e-5));
end HeidlerImpulse;
