within MiniLib.Sub;
model A
  parameter Real k = 2;
  Real y;
equation
  y = k * MiniLib.Constants.pi;
end A;
