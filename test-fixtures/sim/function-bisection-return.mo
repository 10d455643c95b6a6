model FunctionBisectionReturn "A bisection whose output is assigned only in the branch that returns (MLS 12.4.4, 11.2.5) is compiled; the model's state follows it"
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
  Real x(start = 0, fixed = true);
  Real s;
equation
  s = sqrtBisect(1 + time);
  der(x) = s;
end FunctionBisectionReturn;
