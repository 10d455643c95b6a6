// expect: error EX001 line=7 time=0.5 tol=1e-3 message=pole
model PoleAlgebraic "y = 1/(x - 0.5) while x passes 0.5: the integrator must not step over the pole"
  Real x(start = 0, fixed = true);
  Real y;
equation
  der(x) = 1;
  y = 1 / (x - 0.5);
  annotation(experiment(StopTime = 1, Interval = 0.03));
end PoleAlgebraic;
