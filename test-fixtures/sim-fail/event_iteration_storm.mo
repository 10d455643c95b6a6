// expect: error EX001 line=7 time=0.5 tol=1e-6 message=event iteration
// gap: a discrete equation that flips at every iteration is not iterated: the run ends normally
model EventIterationStorm "b flips at every event iteration after t = 0.5: no fixed point"
  Boolean b(start = false, fixed = true);
  Real x(start = 0, fixed = true);
equation
  b = if time > 0.5 then not pre(b) else pre(b);
  der(x) = if b then 1 else -1;
end EventIterationStorm;
