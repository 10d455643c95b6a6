// Top-level inputs with declaration equations (MLS 4.4.2.2, 4.7): the
// binding is an equation of the model, so `color` and `gain` are a
// discrete and an algebraic that equations assign, and only `u`, which
// has none, is a free input set from outside.
model BoundInput
  input Integer color[3] = {255, 0, 0} "Bound Integer input";
  input Real gain = 2 * k "Bound Real input";
  input Real u "Free input";
  parameter Real k = 1.5;
  Real x(start = 1, fixed = true);
  Integer c "Computed from the bound input";
equation
  c = color[1] - 2 * color[2];
  der(x) = -gain * x + u + c / 255;
end BoundInput;
