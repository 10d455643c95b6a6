// The onnx target's algebraic loops (issue 7, session 20): a nonlinear loop
// of three unknowns (the BLT leaves it implicit; tearing computes some from
// the others), solved in the graph by Newton's method with the exact
// Jacobian of the block's tangents.
model NonlinearLoop
  parameter Real a = 2;
  parameter Real b = 0.5;
  Real x1(start = 1, fixed = true);
  Real x2(start = 0.5, fixed = true);
  Real y1(start = 0.3);
  Real y2(start = 0.2);
  Real y3(start = 1);
equation
  y1 + b * sin(y2) + y1 ^ 3 = x1;
  y2 - y1 * y3 = x2;
  y3 = exp(-y2) + a * y1 ^ 2;
  der(x1) = -y1 + x2;
  der(x2) = -a * y2 * y3;
end NonlinearLoop;
