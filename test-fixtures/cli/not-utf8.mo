model Latin1 "café au lait"
  Real x;
equation
  x = 1;
end Latin1;
