// expect: ok line=10 time=1 tol=1e-9 message=left out and checked after the initialization
model InitRedundant "y = 2 and 3 x = 3 both give x = 1 (y = 2 x): consistent but over-determined, so one is left out and checked (MLS 8.6)"
  Real x;
  Real y;
equation
  der(x) = -x;
  y = 2*x;
initial equation
  y = 2;
  3*x = 3;
end InitRedundant;
