// Unknown names and modifiers of elements that do not exist.
model M
  parameter Real gain = 1;
  Real x;
  Real y(strat = 1); // error[ER002]
equation
  x = gainn; // error[ER001]
  y = x;
end M;

model Top
  M m(k = 2); // error[ER002]
  Unknown u; // error[ER001]
end Top;
