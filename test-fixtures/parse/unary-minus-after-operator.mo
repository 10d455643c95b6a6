// MLS A.2.7: a unary minus may only start an arithmetic expression, so
// `2*-y` is not Modelica; `2*(-y)` is.
model UnaryMinus
  Real x;
  Real y = 1;
equation
  x = 2*-y; // error[EP001]
end UnaryMinus;
