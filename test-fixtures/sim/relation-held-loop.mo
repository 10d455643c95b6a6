model RelationHeldLoop "a state whose slope switches at t = 0.55 through a relation that generates events (MLS 8.5), beside a nonlinear algebraic loop (the residual form): the relation keeps its value until the event, so the step across the switching point integrates the slope before it and the state is exactly 0 at the event"
  Real x(start = 0, fixed = true);
  Real y;
  Real z;
equation
  der(x) = if time < 0.55 then 0 else 1;
  y + 0.1*y^3 = x + z;
  z = 3*y - sin(z);
end RelationHeldLoop;
