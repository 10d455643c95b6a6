// Expandable connectors (MLS 9.1.3): a `connect` to an undeclared member
// adds it with the type of the other side; connected expandable
// connectors (a sub-bus inside a bus, arrays of buses) are augmented with
// each other's members; declared members that no connection makes present
// are dropped (`slow`, `i`); two undeclared members cannot be connected.
expandable connector SubBus
end SubBus;

expandable connector Bus
  Real fast;
  Real slow;
  SubBus sub;
end Bus;

expandable connector CellBus
  Real v;
  Real i;
end CellBus;

expandable connector StackBus
  parameter Integer n = 1;
  CellBus cells[n];
end StackBus;

block Source
  output Real y = time;
end Source;
connector IntegerOutput = output Integer;
model Part
  SubBus sub;
  Source s;
  IntegerOutput k = 3;
equation
  connect(s.y, sub.signal);
  connect(k, sub.count);
end Part;
connector RealOutput = output Real;
model Cell
  CellBus bus;
  RealOutput x = 2 * time;
equation
  connect(x, bus.v);
end Cell;
connector RealInput = input Real;
model Top
  Bus bus;
  Bus other;
  Part part;
  Source src;
  RealInput reader;
  Cell cell[2];
  StackBus stack(n = 2);
equation
  connect(src.y, bus.fast);
  connect(part.sub, bus.sub);
  connect(bus.fast, reader);
  connect(cell.bus, stack.cells);
  connect(bus.ghost, other.ghost); // error[EF001]
end Top;
