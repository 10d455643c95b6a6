// Redeclaration rules (MLS 7.3), protected access (MLS 4.1), lookup
// inside classes that are not packages (MLS 5.3.2), a base class that is
// an array type (MLS 4.5.2) and an assert that always fails (MLS 8.3.7).
model A
  final replaceable Real f = 1;
  constant Real k = 2;
  Real nr = 3;
  replaceable Real ok = 4;
protected
  Real hidden = 5;
end A;

model Holder
  Real x = 2;
  model Inner
    Real y = 1;
  end Inner;
protected
  encapsulated model Secret
    Real s = 1;
  end Secret;
end Holder;

type Three = Real[3];

model ArrayPlus
  extends Three; // error[EI006] error[EI006]
  Real extra = 1;
end ArrayPlus;

model Top
  A a1(redeclare Real f = 2); // error[EI009] error[EI009]
  A a2(redeclare Real nr = 2); // error[EI009]
  A a3(redeclare Real ok = 2);
  A a4(redeclare Real k = 2); // error[EI009]
  Real h = a3.hidden; // error[ER005]
  Holder.Inner i; // error[ER005]
  Holder.Secret s; // error[ER005]
  ArrayPlus ap;
equation
  assert(false, "always"); // error[EF003]
end Top;
