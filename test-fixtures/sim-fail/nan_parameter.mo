// expect: error EX001 line=3 time=0 tol=1e-9 message=the parameter `p` is not a number
model NanParameter "a parameter binding that is not a number"
  parameter Real p = sqrt(-1);
  Real x(start = 0, fixed = true);
equation
  der(x) = p;
end NanParameter;
