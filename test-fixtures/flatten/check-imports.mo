// Import rules (MLS 13.2.1) and lookup restrictions (MLS 4.1, 5.3.1,
// 5.3.2): imports name packages or their public elements, one name is
// imported once, a component found in an enclosing class is a constant,
// protected elements and partial classes are not looked into.
package P
  constant Real x = 1;
protected
  constant Real hidden = 2;
end P;

package Q
  constant Real x = 3;
end Q;

model NotPackage
  constant Real c = 4;
  model Inner
    Real z = 5;
  end Inner;
end NotPackage;

partial package Partial
  constant Real w = 6;
end Partial;

model Twice
  import P;
  import P = Q; // error[ER005]
  Real a = P.x;
end Twice;

model Both
  import P.*;
  import Q.*; // error[ER005]
  Real b = x;
end Both;

model FromModel
  import NotPackage.*; // error[ER005]
  Inner i;
end FromModel;

model Alias
  import N = NotPackage.Inner; // error[ER005]
  N n;
end Alias;

model Hidden
  import P.hidden; // error[ER005]
  Real h = hidden;
end Hidden;

model Top
  Integer n = 4; // error[ER005] (reported at the declaration)
  model Nested
    Integer m = n;
  end Nested;
  Nested nested;
  Twice twice;
  Both both;
  FromModel fromModel;
  Alias alias;
  Hidden hidden;
  Real h2 = P.hidden; // error[ER005]
  Real w = Partial.w; // error[ER005]
end Top;
