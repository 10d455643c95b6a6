// A counter incremented by sample(0, 0.1) drives an integrator:
// n = k + 1 on [0.1 k, 0.1 (k + 1)), x is the integral of n.
model SampledCounter
  Integer n(start = 0);
  Real x(start = 0, fixed = true);
equation
  when sample(0, 0.1) then
    n = pre(n) + 1;
  end when;
  der(x) = n;
end SampledCounter;
