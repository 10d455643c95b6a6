model WhenInlinedFunction "A function inlined into a when body is evaluated at the when's events only (MLS 8.3.5): its large intermediate values are assigned by the when, not computed as continuous algebraics; an assert in a branch of a compiled function that is not taken does not fire (MLS 8.3.7)"
  function series "exp(u) to degree 12 (inlined: a large expression)"
    input Real u;
    output Real y;
  protected
    Real term;
  algorithm
    y := 1;
    term := 1;
    for k in 1:12 loop
      term := term*u/k;
      y := y + term;
    end for;
  end series;
  function fail
    input String message;
  algorithm
    assert(false, message);
  end fail;
  function halvings "how often u halves before it is below 1 (a while loop on a run-time value: compiled)"
    input Real u;
    output Integer n;
  protected
    Real v;
  algorithm
    v := u;
    n := 0;
    while v >= 1 loop
      v := v/2;
      n := n + 1;
    end while;
    if n < 0 then
      fail("a negative count");
    end if;
  end halvings;
  Real x(start = 0, fixed = true);
  discrete Real y(start = 0, fixed = true);
  discrete Integer n(start = 0, fixed = true);
equation
  der(x) = 1;
algorithm
  when sample(0.25, 0.5) then
    y := series(x);
    n := halvings(10*x);
  end when;
end WhenInlinedFunction;
