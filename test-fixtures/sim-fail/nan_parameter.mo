// expect: error EX001 line=3 time=0 tol=1e-9 message=the parameter `p` is not a number
model NanParameter "a parameter binding that is not a number (its argument is a parameter: a literal sqrt(-1) is a flatten error, MLS 3.7.1.2)"
  parameter Real p = sqrt(a);
  parameter Real a = -1;
  Real x(start = 0, fixed = true);
equation
  der(x) = p;
end NanParameter;
