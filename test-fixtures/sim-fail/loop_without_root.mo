// expect: error EX001 line=3 time=0 tol=1e-9 message=solved implicitly: `y`
model LoopWithoutRoot "y^2 + 1 = 0 has no real root"
  Real y(start = 1);
  Real x(start = 0, fixed = true);
equation
  y * y + 1 = 0;
  der(x) = y;
end LoopWithoutRoot;
