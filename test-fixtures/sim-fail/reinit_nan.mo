// expect: error EX001 line=7 time=1 tol=1e-3 message=the event update is not finite: log of -
model ReinitNan "a reinit whose new value is log of a negative number"
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
  when x >= 1 then
    reinit(x, log(1 - 2 * pre(x)));
  end when;
  annotation(experiment(StopTime = 2));
end ReinitNan;
