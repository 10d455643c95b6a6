// Type prefixes of components (MLS 4.4.2.2, 9.3, 15.1) and final or
// duplicate modifiers (MLS 7.2.6).
model Sub
  Real x = 1;
end Sub;

connector C
  input Real u;
  Real e;
  flow Real f;
end C;

model M
  final parameter Real k = 1;
  parameter Real p = 2;
end M;

model Top
  stream Real s = 1; // error[EI007]
  parameter Sub sub; // error[EI007]
  input C c; // error[EI007]
  constant C cc; // error[EI007]
  M m1(k = 2); // error[EI009]
  M m2(p = 1, p = 3); // error[EI009]
equation
  c.e = 0;
  cc.e = 0;
end Top;
