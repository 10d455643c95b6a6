// expect: error EX001 line=13 time=0.5 tol=1e-3 message=the variable `y` is not finite: div of 1 and 0
model DivZeroInFunction "the division by zero happens inside a user function"
  function inv
    input Real u;
    output Real y;
  algorithm
    y := 1 / u;
  end inv;
  Real x(start = 0, fixed = true);
  Real y;
equation
  der(x) = 1;
  y = inv(x - 0.5);
  annotation(experiment(StopTime = 1, Interval = 0.1));
end DivZeroInFunction;
