// Specialized-class rules (MLS 4.6), base-class kinds (MLS 7.1.3),
// reserved and duplicate names (MLS 4.2, 4.8), enumeration literals
// (MLS 4.8.5.1).
record R
  input Real x = 1; // error[EI006]
  Real y = 2;
equation // error[EI006]
  y = x;
end R;

connector C
  Real e;
  flow Real f;
protected // error[EI006]
  Real hidden;
end C;

connector Pin
  Real v;
  flow Real i;
end Pin;

block B
  extends Pin; // error[EI006]
  Real Integer = 1; // error[EI008]
  Real z = 2;
  Real z = 3; // error[EI008]
end B;

type E = enumeration(a, b, a, start); // error[EI008] error[EI008]

model Top
  R r;
  C c(hidden = 0); // error[ER005] error[EF001]
  B b;
  E e = E.a;
equation
  c.e = 0;
end Top;
