// A redeclaration of an array component without array dimensions keeps
// the dimensions of the declaration it replaces (MLS 7.3.2).
model Cell
  parameter Real c = 1;
  Real x = c * time;
end Cell;

model FastCell
  extends Cell(c = 2);
end FastCell;

partial model Stack
  parameter Integer n = 2;
  replaceable Cell cells[n];
end Stack;

model Top
  extends Stack(n = 3, redeclare FastCell cells(each c = 4));
end Top;
