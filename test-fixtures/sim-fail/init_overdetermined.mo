// expect: error ED005 line=7 time=none message=x
model InitOverdetermined "x is fixed at 0 and an initial equation asks for 1"
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
initial equation
  x = 1;
end InitOverdetermined;
