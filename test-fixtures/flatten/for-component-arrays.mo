// Iterations that index arrays of components with their iterator are
// expanded, since the flat model has no arrays of components: array
// constructors (MLS 10.4.1, the last iterator varying slowest, 10.4.1.2),
// reductions (MLS 10.3.4.1), for-equations (MLS 8.3.2), also when a range
// depends on an enclosing iterator, and for-statements (MLS 11.2.2);
// slices of arrays of components (MLS 10.5); an if-expression whose
// condition selects a branch once unrolled (`vol[i - 1]` with `i = 1` is
// never used); the sum over an empty array of components is zero
// (MLS 10.3.4). Loops over plain variables stay loops.
model Volume
  Real p;
  Real T = 300;
end Volume;

model PlugToPin
  parameter Integer m = 3;
  parameter Integer k = 2;
  Volume v[m];
  Real y;
equation
  y = v[k].p;
  for j in 1:m loop
    v[j].p = j;
  end for;
end PlugToPin;

model Top
  parameter Integer n = 3;
  Volume vol[n];
  Real ps[n] = {vol[i].p for i in 1:n};
  Real total = sum(vol[i].T for i in 1:n);
  Real grid[n, 2] = {vol[i].p * j for j in 1:2, i in 1:n};
  Real acc[n];
  Real pv[2] = vol[2:3].p;
  Real prev[n];
  Volume none[0];
  Real s0 = sum(none.p);
  Real w[n];
  Real z;
  PlugToPin plug(k = 3);
equation
  for i in 1:n loop
    vol[i].p = i;
    acc[i] = sum(vol[j].p for j in 1:i);
    prev[i] = if i == 1 then 0 else vol[i - 1].p;
  end for;
  for i in 1:n loop
    w[i] = 2 * i;
  end for;
algorithm
  z := 0;
  for i in 1:n loop
    z := z + vol[i].p;
  end for;
end Top;
