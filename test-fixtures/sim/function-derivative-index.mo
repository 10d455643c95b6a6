model FunctionDerivativeIndex "Index reduction differentiates a constraint through a compiled function: its derivative function is the forward-mode derivative of the function's algorithm (MLS 12.7.1)"
  function cbrtNewton "Cube root of a >= 1 by Newton's method"
    input Real a;
    output Real y;
  protected
    Real dy = 1;
  algorithm
    y := a;
    while abs(dy) > 1e-15 * y loop
      dy := (y ^ 3 - a) / (3 * y ^ 2);
      y := y - dy;
    end while;
  end cbrtNewton;
  Real x(start = 1, fixed = true);
  Real y(start = 1);
equation
  der(x) + der(y) = 2;
  y = cbrtNewton(x);
end FunctionDerivativeIndex;
