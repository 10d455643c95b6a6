model NonlinearCapacitor "A derivative in an algebraic loop with a coefficient that is not constant, (1 + v^2) der(v): the residual form reads it through an unknown w = der(v), so the mass matrix stays constant (v solves ln v + v^2/2 = 1/2 - t)"
  Real v(start = 1, fixed = true);
  Real i;
equation
  (1 + v^2)*der(v) + sin(i) - sin(der(v)) = -v;
  i = der(v);
end NonlinearCapacitor;
