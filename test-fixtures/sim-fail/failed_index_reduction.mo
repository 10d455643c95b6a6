// expect: error ED003 line=7 time=none message=y
model FailedIndexReduction "x is given twice (der(x) = 1 and x = time): nothing determines y"
  Real x;
  Real y;
equation
  der(x) = 1;
  x = time;
end FailedIndexReduction;
