// Subtyping of redeclarations (MLS 7.3.2, 6.4) and of inner/outer pairs
// (MLS 5.4): a replacing class has every public component of the
// constraining type, with subtype types; enumerations need the same
// literals; an outer element has no modification and the dimensions of
// its inner element.
model A
  Real x = 1;
end A;

model B
  Real x = 2;
  Real y = 3;
end B;

model Holder
  replaceable B b;
  replaceable model M = B constrainedby B;
  M m;
end Holder;

type E1 = enumeration(one, two);
type E2 = enumeration(two, three);

model UsesOuter
  outer Real p;
  outer Integer k; // error[EI009]
  outer parameter Real q = 2; // error[EI005]
  outer E2 e; // error[EI009]
  outer Real v; // error[EI005]
end UsesOuter;

model Top
  Holder ok(redeclare B b);
  Holder h1(redeclare A b); // error[EI009]
  Holder h2(redeclare model M = A); // error[EI009]
  replaceable A c constrainedby B; // error[EI009]
  inner Real p = 1;
  inner Real k = 2;
  inner parameter Real q = 1;
  inner E1 e = E1.one;
  inner Real v[2] = {1, 2};
  UsesOuter u;
end Top;
