model InitSecondDerivative "two inertias on an ideal gear: index reduction keeps one pair of states and differentiates phi2 = r phi1 twice; the initial equation der(v) = -2 on the sensed speed v = der(phi2) reads der(der(phi2)), redundant with phi1 = 0.5 (the acceleration follows from the angle) and consistent"
  parameter Real r = 2;
  parameter Real J1 = 1;
  parameter Real J2 = 0.5;
  parameter Real k = 3;
  Real phi1;
  Real w1;
  Real phi2;
  Real w2;
  Real tau;
  Real v;
equation
  w1 = der(phi1);
  J1*der(w1) = -k*phi1 - tau;
  phi2 = r*phi1;
  w2 = der(phi2);
  J2*der(w2) = r*tau;
  v = der(phi2);
initial equation
  phi1 = 0.5;
  der(v) = -2.0;
end InitSecondDerivative;
