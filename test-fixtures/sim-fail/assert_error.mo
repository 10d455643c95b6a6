// expect: error EX001 line=6 time=0.5 tol=1e-6 message=x too large
model AssertError "assert(x < 0.5) fails when x reaches 0.5"
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
  assert(x < 0.5, "x too large");
end AssertError;
