// A Schmitt trigger without states (MSL OpAmps.SchmittTrigger's circuit):
// the node v between the input resistor R1 and the feedback resistor R2
// of an op-amp whose output is its gain V0 times v, limited to +-15 V by
// noEvent. (vin - v)/R1 = (v - vout)/R2 has for |vin| < 15 R1/R2 - 16/15
// 15/V0 = 0.99893 three solutions (the two saturated ones and the unstable
// linear one). vin falls from 2 to -2: the high branch v = 15/16 (vin + 1)
// ends at vin = -0.99893 (t = 0.74973), a fold; the solution continues on
// the low branch v = 15/16 (vin - 1).
model SchmittFold
  parameter Real V0 = 15000;
  parameter Real R1 = 1000;
  parameter Real R2 = 15000;
  Real vin;
  Real v;
  Real vout;
equation
  vin = 2 - 4*time;
  (vin - v)/R1 = (v - vout)/R2;
  vout = noEvent(if V0*v > 15 then 15 else if V0*v < -15 then -15 else V0*v);
  annotation(experiment(StopTime = 1, Interval = 0.05));
end SchmittFold;
