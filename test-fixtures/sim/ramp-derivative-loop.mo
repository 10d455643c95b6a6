model RampDerivativeLoop "a ramp that starts at t = 0.55 drives a flux through a loop of two reluctances; the coil voltage is the flux's derivative (index reduction), and the row recorded after the event has the new slope"
  parameter Real N = 10 "turns";
  parameter Real R1 = 2 "reluctance";
  parameter Real R2 = 3 "reluctance";
  Real i "a current forced by the ramp";
  Real Phi "flux";
  Real V1 "magnetic voltage across R1";
  Real V2 "magnetic voltage across R2";
  Real v "coil voltage";
equation
  i = if time < 0.55 then 0 else 3*(time - 0.55);
  N*i = V1 + V2;
  V1 = R1*Phi;
  V2 = R2*Phi;
  v = N*der(Phi);
end RampDerivativeLoop;
