// MLS 9.2: potentials equal, flows sum to zero, unconnected flows are zero.
connector Pin
  Real v;
  flow Real i;
end Pin;

model Resistor
  parameter Real R = 1;
  Pin p, n;
equation
  p.v - n.v = R*p.i;
  p.i + n.i = 0;
end Resistor;

model Ground
  Pin p;
equation
  p.v = 0;
end Ground;

model Circuit
  Resistor r1(R = 2), r2;
  Ground g;
equation
  connect(r1.n, r2.p);
  connect(r2.n, g.p);
  connect(r1.p, g.p);
end Circuit;
