model Tank
  Real level;
equation
  der(level) = -level;
end Tnak; // error[EP003]
