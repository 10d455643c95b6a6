// An RC circuit written with connectors (MLS 9.2): a 1 V source charges a
// 1 F capacitor through a 1 Ohm resistor: v = 1 - exp(-t).
connector Pin
  Real v;
  flow Real i;
end Pin;

partial model TwoPin
  Pin p, n;
  Real v;
  Real i;
equation
  v = p.v - n.v;
  0 = p.i + n.i;
  i = p.i;
end TwoPin;

model Resistor
  extends TwoPin;
  parameter Real R = 1;
equation
  v = R*i;
end Resistor;

model Capacitor
  extends TwoPin;
  parameter Real C = 1;
equation
  C*der(v) = i;
end Capacitor;

model ConstantVoltage
  extends TwoPin;
  parameter Real V = 1;
equation
  v = V;
end ConstantVoltage;

model Ground
  Pin p;
equation
  p.v = 0;
end Ground;

model RCCircuit
  Resistor r(R = 1);
  Capacitor c(C = 1, v(start = 0, fixed = true));
  ConstantVoltage source(V = 1);
  Ground ground;
equation
  connect(source.p, r.p);
  connect(r.n, c.p);
  connect(c.n, source.n);
  connect(source.n, ground.p);
  annotation(experiment(StopTime = 3, Interval = 0.1));
end RCCircuit;
