model Ok "A model with no problems"
  parameter Real k = 2;
  Real x(start = 1);
equation
  der(x) = -k * x;
end Ok;
