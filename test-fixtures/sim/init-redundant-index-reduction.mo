model InitRedundantIndexReduction "A damper in series with a spring, nothing else: c phi + d w = 0 ties the two states, index reduction keeps one, and the initial equations give both consistently (MLS 8.6: the redundant one is left out and checked)"
  parameter Real c = 2;
  parameter Real d = 1;
  Real phi;
  Real w;
  Real a;
equation
  w = der(phi);
  a = der(w);
  c*phi + d*w = 0;
initial equation
  phi = 0.1;
  w = -0.2;
end InitRedundantIndexReduction;
