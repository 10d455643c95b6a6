// Functions whose control flow depends on values known only during
// simulation, without `while` loops or run-time `for` ranges, so that the
// Python targets express them as if-converted graphs (codegen's
// function_py.rs): nested `if`s of many branches (Fluid's regFun3 shape),
// a `return` inside a branch, an `assert`, an index by a run-time
// Integer, and a `for` loop over a range known at generation with a
// run-time `break`, with two outputs. (causa-dae inlines a small function
// without loops; regPieces' 120-term bump makes it too large to inline.) Each target's right-hand side at
// random points equals the native evaluation; the consumer tests also
// differentiate it.
model PyFunctions
  function regPieces "A C1 curve through (x0, y0) and (x1, y1) with slopes d0, d1, nested branches as Fluid.Utilities.regFun3"
    input Real x;
    input Real x0;
    input Real x1;
    input Real y0;
    input Real y1;
    input Real d0;
    input Real d1;
    output Real y;
  protected
    Real h = x1 - x0;
    Real t;
    Real Delta0 = (y1 - y0) / h;
    Real a;
    Real b;
    Real w = 0;
  algorithm
    assert(d0 > -10, "regPieces needs d0 > -10");
    t := (x - x0) / h;
    if abs(Delta0) <= 100 * 1e-15 or abs(y1 - y0) > 1e3 then
      y := y0 + (y1 - y0) * t;
      return;
    end if;
    if x <= x0 then
      if d0 >= 0 then
        y := y0 + d0 * (x - x0);
      else
        y := y0 - d0 * (x - x0) ^ 2;
      end if;
    elseif x >= x1 then
      if d1 >= 0 then
        y := y1 + d1 * (x - x1);
      elseif d1 > -1 then
        y := y1 + d1 * (x - x1) / (1 + (x - x1) ^ 2);
      else
        y := y1 - (x - x1) ^ 2;
      end if;
    else
      // A smooth bump of 120 terms: the inlined body outgrows causa-dae's
      // COMPILE_SIZE, as regFun3's does, and the call stays compiled.
      for k in 1:120 loop
        w := w + (t * (1 - t)) ^ 2 * sin(k * t) / (k * k * k);
      end for;
      a := 3 * Delta0 - 2 * d0 - d1 + w;
      b := d0 + d1 - 2 * Delta0;
      if a * b > 0 then
        if t < 0.5 then
          y := y0 + h * (d0 * t + a * t ^ 2 + b * t ^ 3);
        else
          y := y0 + h * (d0 * t + a * t ^ 2) + h * b * t ^ 3;
        end if;
      elseif a > 0 then
        y := y0 + h * t * (d0 + t * (a + t * b));
      else
        y := y0 + (y1 - y0) * t * t * (3 - 2 * t) + h * t * (1 - t) * (d0 * (1 - t) - d1 * t);
      end if;
    end if;
  end regPieces;
  function clampReturn "x clamped into [lo, hi], each bound tried in turn, returning from the loop; asserts lo <= hi"
    input Real x;
    input Real lo;
    input Real hi;
    output Real y;
  protected
    Real b[2] = {lo, hi};
  algorithm
    assert(lo <= hi, "clampReturn needs lo <= hi");
    y := x;
    for i in 1:2 loop
      if (i == 1 and x < b[i]) or (i == 2 and x > b[i]) then
        y := b[i];
        return;
      end if;
    end for;
  end clampReturn;
  function pickTable "w[k] * x for k = integer(u): the row of a run-time Integer"
    input Real w[4];
    input Real u;
    input Real x;
    output Real y;
  algorithm
    y := w[integer(u)] * x + w[5 - integer(u)];
  end pickTable;
  function hornerBreak "The sum of c[i] x^(i-1) and its derivative, the terms up to the first one below tol (> 0), plus c[integer(u)]"
    input Real c[6];
    input Real x;
    input Real tol;
    input Real u;
    output Real s;
    output Real ds;
  protected
    Real p = 1;
    Real dp = 0;
  algorithm
    s := 0;
    ds := 0;
    for i in 1:size(c, 1) loop
      s := s + c[i] * p;
      ds := ds + c[i] * dp;
      if abs(c[i] * p) < tol then
        break;
      end if;
      dp := dp * x + p;
      p := p * x;
    end for;
    assert(tol > 0, "hornerBreak needs tol > 0");
    s := s + c[integer(u)];
  end hornerBreak;
  parameter Real w[4] = {1.5, -2, 0.5, 3};
  parameter Real c[6] = {1, 0.5, 0.25, 0.125, 0.0625, 0.03125};
  Real x1(start = 0.5, fixed = true);
  Real x2(start = 0.3, fixed = true);
  Real x3(start = -0.2, fixed = true);
  Real r;
  Real q;
  Real k;
  Real s;
  Real ds;
equation
  r = regPieces(x1, -0.5, 0.8, 0.1 * x3, 1 + x2 ^ 2, x2, x3);
  q = clampReturn(x2 + x3, -0.4, 0.6 + 0.1 * x1 ^ 2);
  k = pickTable(w, 1 + 3 * min(abs(x3), 0.99), x1);
  (s, ds) = hornerBreak(c, x2, 1e-3 * (1 + x1 ^ 2), 1 + 5 * min(abs(x1), 0.99));
  der(x1) = -0.2 * x1 + r / 5 + q;
  der(x2) = -x2 + k / 10 + 0.1 * s;
  der(x3) = 0.05 * ds - 0.3 * x3 + 0.1 * r;
  annotation(experiment(StopTime = 2, Interval = 0.01, Tolerance = 1e-10));
end PyFunctions;
