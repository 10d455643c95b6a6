model TankZeroStart "A tank whose mass and energy are states with start 0 where h = H/m is 0/0: the level and the temperature fix them (MLS 8.6), the initialization starts from their nominal values"
  parameter Real A = 0.002 "Cross area";
  parameter Real cp = 2;
  parameter Real k = 0.5 "Outflow per mass";
  Real m "Mass";
  Real H "Enthalpy";
  Real h = H/m;
  Real T = h/cp;
  Real level(start = 0.5, fixed = true) = m/(1000*A);
initial equation
  T = 300;
equation
  der(m) = -k*m;
  der(H) = -k*m*h;
end TankZeroStart;
