// expect: error EX001 line=6 time=0 tol=1e-9 message=div of 1 and 0
model DivZeroParameter "x/d with d = 0: an infinite derivative at the start"
  parameter Real d = 0;
  Real x(start = 1, fixed = true);
equation
  der(x) = x / d;
end DivZeroParameter;
