// No states: `y` is solved by Newton at each step. The event at
// t = 0.123 restarts the steps off the output grid (0.223, 0.323, ...),
// so the output points in between need their own solution: a line
// between two solutions does not solve the equation there (sin is not
// linear over a step). Reference: y^3 + y = g solved at each point.
model StatelessEvent
  Real y(start = 1);
  Real g;
equation
  g = if time >= 0.123 then 2 + sin(10*time) else 1 + sin(10*time);
  y^3 + y = g;
end StatelessEvent;
