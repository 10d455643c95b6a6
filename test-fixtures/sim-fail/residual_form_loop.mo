// expect: error EX001 line=4 time=1 tol=1e-2 message=solved implicitly: `y`
model ResidualFormLoop "an implicit derivative with an algebraic loop that loses its root at t = 1"
  Real x(start = 0, fixed = true);
  Real y(start = 1);
equation
  der(x) + x * der(x) = 1 + x;
  y * y + x = 1;
  annotation(experiment(StopTime = 2));
end ResidualFormLoop;
