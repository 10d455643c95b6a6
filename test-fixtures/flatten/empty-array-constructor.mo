// An array constructor expanded over an empty range is printed as
// `fill(0.0, 0)`: `{}` is not an expression (MLS 10.4), and the flat
// output must parse again.
model Cell
  Real x = time;
end Cell;

model Top
  parameter Integer n = 0;
  Cell cells[n];
  Real y[n] = {cells[i].x for i in 1:n};
end Top;
