// A field of a record component bound as a whole (`data = data`) has the
// field of the binding's value, also as an array size (MLS 7.2.3, 10.1).
record StackData
  parameter Integer ns = 1;
  parameter Integer np = 1;
  parameter Real q[ns, np] = fill(1, ns, np);
end StackData;

model Stack
  parameter StackData data;
  Real soc[data.ns, data.np] = data.q * time;
end Stack;

model Top
  parameter StackData data(ns = 3, np = 2);
  Stack stack(data = data);
end Top;
