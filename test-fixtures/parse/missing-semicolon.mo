model MissingSemicolon
  Real x // error[EP002]
  Real y;
equation
  x = y;
  y = 1;
end MissingSemicolon;
