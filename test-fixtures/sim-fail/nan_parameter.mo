// expect: error EX001 line=4 time=0 tol=1e-9 message=sqrt
// gap: a NaN parameter binding is not traced (the non-finite value is an input of f)
model NanParameter "a parameter binding that is not a number"
  parameter Real p = sqrt(-1);
  Real x(start = 0, fixed = true);
equation
  der(x) = p;
end NanParameter;
