// MLS 9.4: a ring of overconstrained connectors. Every element joins its two
// reference records by `Connections.branch`; the source holds the definite
// root. The ring closes a loop, so one connection is left out of the
// spanning tree; its `equalityConstraint` returns a residue of size 0 and
// stands for no equation. The ground is a potential root of that subgraph
// but not selected (`Connections.isRoot` is false, its `gamma = 0` is not
// used); the second ground is the only potential root of its own subgraph
// and is selected. `Connections.rooted` tells which end of a branch is
// closer to the root: r2 is connected the other way round.
//
// I = 0.5 through r1 and r2 (1 Ohm each): r1.p.v = 1, r1.n.v = 0.5;
// gamma = 2 time everywhere in the first subgraph, 0 in the second.
type Angle = Real(unit = "rad");

record Reference
  Angle gamma;
  function equalityConstraint
    input Reference reference1;
    input Reference reference2;
    output Real residue[0];
  algorithm
  end equalityConstraint;
end Reference;

connector Pin
  Real v;
  flow Real i;
  Reference reference;
end Pin;

partial model TwoPin
  Pin p, n;
  Real pCloser = if Connections.rooted(p.reference) then 1 else 0;
equation
  Connections.branch(p.reference, n.reference);
  p.reference.gamma = n.reference.gamma;
  p.i + n.i = 0;
end TwoPin;

model Resistor
  extends TwoPin;
  parameter Real R = 1;
equation
  p.v - n.v = R*p.i;
end Resistor;

model Source "A current source: I leaves at p"
  extends TwoPin;
  parameter Real I = 0.5;
equation
  Connections.root(p.reference);
  p.reference.gamma = 2*time;
  p.i = -I;
end Source;

model Ground
  Pin p;
  Real isRoot = if Connections.isRoot(p.reference) then 1 else 0;
equation
  Connections.potentialRoot(p.reference, 256);
  if Connections.isRoot(p.reference) then
    p.reference.gamma = 0;
  end if;
  p.v = 0;
end Ground;

model OverconstrainedRing
  Source source;
  Resistor r1, r2;
  Ground ground;
  Ground ground2;
  Resistor r3;
equation
  connect(source.p, r1.p);
  connect(r1.n, r2.n);
  connect(r2.p, ground.p);
  connect(ground.p, source.n);
  // A second subgraph without a definite root: a loop through r3.
  connect(r3.p, ground2.p);
  connect(r3.n, ground2.p);
  annotation(experiment(StopTime = 1, Interval = 0.25));
end OverconstrainedRing;
