model FunctionWhileNewton "A function whose while loop runs a number of Newton steps that depends on a state is compiled and called during simulation (MLS 12.4); its two outputs are two calls"
  function cbrtNewton "Cube root of a >= 1 by Newton's method, and its square"
    input Real a;
    output Real y;
    output Real y2;
  protected
    Real dy = 1;
  algorithm
    y := a;
    while abs(dy) > 1e-15 * y loop
      dy := (y ^ 3 - a) / (3 * y ^ 2);
      y := y - dy;
    end while;
    y2 := y * y;
  end cbrtNewton;
  Real x(start = 1, fixed = true);
  Real z(start = 0, fixed = true);
  Real r;
  Real r2;
equation
  der(x) = 1;
  (r, r2) = cbrtNewton(x);
  der(z) = r;
end FunctionWhileNewton;
