// Types and shapes of operands, conditions and bindings (MLS 6.7, 8.3.4,
// 8.3.7, 10.6).
model Top
  Real a[2] = {1, 2};
  Real b[3] = {1, 2, 3};
  Real c[2] = a + b; // error[ET001]
  Real d[2] = 1 + a; // error[ET001]
  Real e[2] = a / a; // error[ET001]
  Integer n = 4 / 2; // error[ET001]
  Boolean f = 1 and true; // error[ET001]
  Real ok[2] = 2 .* a + {1, 1};
equation
  if 1 then // error[ET001]
    assert(true, 42); // error[ET001]
  end if;
end Top;
