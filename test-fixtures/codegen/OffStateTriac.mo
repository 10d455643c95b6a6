// An ideal triac, as the MSL's (Analog.Examples.IdealTriacCircuit): two
// antiparallel ideal thyristors, both off, with an R-C snubber, behind a
// resistor from a sine source. Its algebraic loop has rows of the
// 1e-5 S off-state conductance beside rows of 1 and 100 ohm: CasADi's
// Newton, which stops before taking a step below its step test, left the
// thyristors' s 1e-13 off, and der(vC), exactly a balance of 1e-5 A
// currents, -1.45e-16 where every other evaluation gives 0 to 1e-20.
model OffStateTriac
  parameter Real R = 20;
  parameter Real Ron = 1e-5;
  parameter Real Goff = 1e-5;
  parameter Real Vknee = 0.8;
  parameter Real Rdis = 100;
  parameter Real Cdis = 0.005;
  parameter Real A = 5;
  parameter Real f = 2;
  parameter Boolean fire = false;
  Real vC(start = 0, fixed = true) "snubber capacitor voltage";
  Real V;
  Real iR;
  Real vn "the triac's node";
  Real s1(start = 0);
  Real s2(start = 0);
  Real i1;
  Real i2;
  Real iC;
  Boolean off1(start = true);
  Boolean off2(start = true);
equation
  V = A * sin(2 * 3.141592653589793 * f * time);
  V - vn = R * iR;
  vn = s1 * (if off1 then 1 else Ron) + Vknee;
  i1 = s1 * (if off1 then Goff else 1) + Goff * Vknee;
  -vn = s2 * (if off2 then 1 else Ron) + Vknee;
  i2 = s2 * (if off2 then Goff else 1) + Goff * Vknee;
  off1 = s1 < 0 or not fire;
  off2 = s2 < 0 or not fire;
  vn - vC = Rdis * iC;
  Cdis * der(vC) = iC;
  iR = i1 - i2 + iC;
end OffStateTriac;
