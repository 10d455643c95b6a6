model Alignment "Hand-made alignment survives; plain continuations are re-indented"
  Real y;
  Real z = 1 +
               2 "over-indented continuation, re-indented";
  Real w = f(a,
             b) "aligned with the first argument";
equation
  if initType == 1 or
     initType == 2 then
         y = 0;
  end if;
  y = a*b +
      c*d;
  z = g(
        p,
        T,
        X);
end Alignment;
