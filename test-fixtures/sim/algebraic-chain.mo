// An algebraic chain with an alias and a negated alias:
// y = z / 2, z = u, u = -w, w = -x, so der(x) = -x / 2.
model AlgebraicChain
  Real x(start = 1, fixed = true);
  Real y;
  Real z;
  Real u;
  Real w;
equation
  der(x) = -y;
  y = 0.5*z;
  z = u;
  u = -w;
  w + x = 0;
end AlgebraicChain;
