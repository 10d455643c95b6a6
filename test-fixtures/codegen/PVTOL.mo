// The planar vertical take-off and landing aircraft (PVTOL): a rigid body
// in the vertical plane with a thrust T along its body axis and a moment M.
// The textbook linearisation at hover (theta = 0, T = m*g, M = 0) is
// A = [0 I; 0 G], G = [0 0 -g; 0 0 0; 0 0 0], B = [0; 0; 0; 0 0; 1/m 0; 0 1/J].
model PVTOL "planar VTOL"
  parameter Real m(unit = "kg") = 2.496 "mass";
  parameter Real J(unit = "kg.m2") = 0.0344 "moment of inertia";
  parameter Real g(unit = "m/s2") = 9.80665 "gravity";
  input Real T(unit = "N") "thrust";
  input Real M(unit = "N.m") "moment";
  Real x(start = 0, fixed = true, unit = "m") "horizontal position";
  Real z(start = 0, fixed = true, unit = "m") "height";
  Real theta(start = 0, fixed = true, unit = "rad") "pitch angle";
  Real vx(start = 0, fixed = true, unit = "m/s") "horizontal velocity";
  Real vz(start = 0, fixed = true, unit = "m/s") "vertical velocity";
  Real omega(start = 0, fixed = true, unit = "rad/s") "pitch rate";
equation
  der(x) = vx;
  der(z) = vz;
  der(theta) = omega;
  der(vx) = -T/m*sin(theta);
  der(vz) = T/m*cos(theta) - g;
  der(omega) = M/J;
end PVTOL;
