// expect: error EX001 line=6 time=0 tol=1e-9 message=log
model LogZeroParameter "log(0) in the right-hand side from the start"
  parameter Real p = 0;
  Real x(start = 0, fixed = true);
equation
  der(x) = log(p);
end LogZeroParameter;
