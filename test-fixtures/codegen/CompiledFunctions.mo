// Functions whose control flow depends on values known only during
// simulation, called as compiled functions (context 1.7): a while loop
// with two outputs, a bisection that returns from inside its loop and
// asserts, a for loop with a run-time bound indexing an array by its
// iterator, a callee, and an index out of range (NaN). Each target's
// right-hand side at random points equals the native evaluation.
model CompiledFunctions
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
  function sqrtBisect "Square root of a >= 0 by bisection"
    input Real a;
    input Real tol = 1e-13;
    output Real y;
  protected
    Real lo = 0;
    Real hi = max(1, a);
    Real mid;
  algorithm
    assert(a >= 0, "sqrtBisect needs a >= 0");
    while true loop
      mid := (lo + hi) / 2;
      if hi - lo <= tol * hi then
        y := mid;
        return;
      elseif mid * mid > a then
        hi := mid;
      else
        lo := mid;
      end if;
    end while;
  end sqrtBisect;
  function headSum "The sum of the first min(integer(u), size(w, 1)) elements of w, each through sqrtBisect"
    input Real w[:];
    input Real u;
    output Real s;
  protected
    Integer n = min(integer(u), size(w, 1));
  algorithm
    s := 0;
    for i in 1:n loop
      s := s + sqrtBisect(w[i]) + mod(w[i], 2.5) - div(w[i], 2);
      if s > 100 then
        break;
      end if;
    end for;
  end headSum;
  function pick "w[k] for k = integer(u) halved until at most 1: NaN (a failed call) for k outside 1..3"
    input Real w[3];
    input Real u;
    output Real y;
  algorithm
    y := w[integer(u)];
    while abs(y) > 1 loop
      y := y / 2;
    end while;
  end pick;
  parameter Real w[5] = {1, 2, 3, 4, 5};
  Real x1(start = 1.5, fixed = true);
  Real x2(start = 0.3, fixed = true);
  Real r;
  Real r2;
  Real s;
  Real q;
equation
  (r, r2) = cbrtNewton(1 + x1 ^ 2);
  s = headSum(w, 0.5 + 3 * abs(x2));
  q = pick({x1, x2, 2}, 1 + abs(x2));
  der(x1) = -0.1 * x1 + r - r2 / 4;
  der(x2) = s / 10 - x2 + q / 5;
  annotation(experiment(StopTime = 2, Interval = 0.01, Tolerance = 1e-10));
end CompiledFunctions;
