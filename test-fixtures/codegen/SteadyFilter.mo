// A Chebyshev filter's second-order section in state-space form (the
// realization of Modelica.Blocks.Continuous.Filter) initialized at its
// steady state (MLS 8.6: der(x) = 0 determines x): at the initial point
// der(x) is a cancellation, exactly zero in the reals, and the rounding of
// terms of size ~1 in doubles, which differs between evaluation orders.
model SteadyFilter
  parameter Real r = -10.566370614359172;
  parameter Real a = -2.8767049567453573;
  parameter Real b = 10.335454707416416;
  parameter Real ku = 11.46521826476466;
  parameter Real u = 0.1;
  Real x1;
  Real x2;
  Real x3;
initial equation
  der(x1) = 0;
  der(x2) = 0;
  der(x3) = 0;
equation
  der(x1) = r*(x1 - u);
  der(x2) = a*x2 - b*x3 + ku*x1;
  der(x3) = b*x2 + a*x3;
end SteadyFilter;
