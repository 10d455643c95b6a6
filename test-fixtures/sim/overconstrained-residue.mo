// MLS 9.4: a loop of overconstrained connectors whose `equalityConstraint`
// returns a residue of size 1. Each joint adds its free angle q along its
// branch; the connection that closes the loop is left out of the spanning
// tree, and its residue `a.theta - b.theta = 0` determines the angle of the
// second joint: j1.q + j2.q = 0, so j2.q = -time.
record Orientation
  Real theta;
  function equalityConstraint
    input Orientation o1;
    input Orientation o2;
    output Real residue[1];
  algorithm
    residue := {o1.theta - o2.theta};
  end equalityConstraint;
end Orientation;

connector Frame
  Orientation R;
end Frame;

model Joint
  Frame a, b;
  Real q;
equation
  Connections.branch(a.R, b.R);
  b.R.theta = a.R.theta + q;
end Joint;

model World
  Frame f;
equation
  Connections.root(f.R);
  f.R.theta = 0;
end World;

model OverconstrainedResidue
  World world;
  Joint j1, j2;
equation
  connect(world.f, j1.a);
  connect(j1.b, j2.a);
  connect(j2.b, world.f);
  j1.q = time;
  annotation(experiment(StopTime = 1, Interval = 0.25));
end OverconstrainedResidue;
