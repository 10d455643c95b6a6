// Discretes given their initial values by initial equations (MLS 8.6),
// as Modelica.Blocks.Math.SignalExtrema: `y_min = u` at the start, then
// the running extrema of u at each sample instant. The initial equations
// of y_min and y_max are not equations of the states' initialization
// (there is no free state): they give the discretes their values.
model InitialDiscrete
  parameter Real Ts = 0.1;
  Real x(start = 1, fixed = true);
  Real u;
  discrete Real y_min;
  discrete Real y_max;
initial equation
  y_min = u;
  y_max = u;
equation
  u = sin(10*time) + x;
  der(x) = -x;
  when sample(Ts, Ts) then
    y_min = min(u, pre(y_min));
    y_max = max(u, pre(y_max));
  end when;
  annotation(experiment(StopTime = 2, Interval = 0.05));
end InitialDiscrete;
