model FunctionalArgument "A function with a functional input argument (MLS 12.4.2.1) solved by a user root finder: the argument binds the run-time parameter of the residual (a partial application), the bisection's while-loop runs during simulation (compiled function)"
  partial function Residual
    input Real u;
    output Real y;
  end Residual;
  function cubic "y = u^3 - c"
    extends Residual;
    input Real c;
  algorithm
    y := u^3 - c;
  end cubic;
  function solve "Bisection on [a, b] to 1e-13"
    input Residual f;
    input Real a;
    input Real b;
    output Real u;
  protected
    Real lo = a;
    Real hi = b;
    Real mid;
  algorithm
    while hi - lo > 1e-13 loop
      mid := (lo + hi)/2;
      if f(lo)*f(mid) <= 0 then
        hi := mid;
      else
        lo := mid;
      end if;
    end while;
    u := (lo + hi)/2;
  end solve;
  Real c = 1 + time;
  Real r = solve(function cubic(c = c), 0, 3);
  Real x(start = 0, fixed = true);
equation
  der(x) = r;
end FunctionalArgument;
