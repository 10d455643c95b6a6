// Errors of expandable connectors (MLS 9.1.3): a `flow` component in an
// expandable connector, an expression reading a member that no connection
// makes present, and connected variables of different types (MLS 9.3).
expandable connector FlowBus
  flow Real i; // error[EF001]
end FlowBus;
connector RealOutput = output Real;
expandable connector Bus
  Real x;
  Integer k;
end Bus;

type Mode = enumeration(off, on);

model Top
  Bus bus;
  FlowBus fb;
  RealOutput y = time;
  Mode m = Mode.on;
  Real r = bus.x; // error[ER001]
equation
  connect(y, bus.signal);
  connect(m, bus.k); // error[EF001]
end Top;
