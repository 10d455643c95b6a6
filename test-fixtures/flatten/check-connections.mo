// What `connect` may join (MLS 9.3, 9.3.1, 15.1): connected variables of
// the same variability and causality class, equal constants and
// parameters, one source per connection set; primitive connectors need a
// direction and stream connectors exactly one flow.
connector CIn
  input Real x;
end CIn;

connector COut
  output Real x;
end COut;

connector CPlain
  Real x;
  output Real e;
  flow Real f;
end CPlain;

connector CConst
  constant Real x = 1;
  Real e;
  flow Real f;
end CConst;

connector CParam
  parameter Real x = 1;
  Real e;
  flow Real f;
end CParam;

connector CMixed
  input Real x;
  Real e;
  flow Real f;
end CMixed;

connector CVal
  parameter Real c;
  Real e;
  flow Real f;
end CVal;

connector Bare = Real;

connector S
  stream Real s;
end S;

model Sources
  COut o1;
  COut o2;
  COut o3;
  CIn i;
  CPlain p;
  CMixed m;
  CConst k;
  CParam q;
  CVal v1(c = 1);
  CVal v2(c = 2);
end Sources;

model Top
  Sources s;
  Bare bare; // error[EF001]
  S st; // error[EF001]
equation
  connect(s.o1, s.o2); // error[EF001]
  connect(s.o3, s.i);
  connect(s.m, s.p); // error[EF001]
  connect(s.k, s.q); // error[EF001]
  connect(s.v1, s.v2); // error[EF001]
end Top;
