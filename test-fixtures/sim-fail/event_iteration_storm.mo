// expect: error EX001 line=3 time=0.5 tol=1e-6 message=event iteration did not reach a fixed point in 100 iterations; still changing: `b`
model EventIterationStorm "b flips at every event iteration after t = 0.5: no fixed point"
  Boolean b(start = false, fixed = true);
  Real x(start = 0, fixed = true);
equation
  b = if time > 0.5 then not pre(b) else pre(b);
  der(x) = if b then 1 else -1;
end EventIterationStorm;
