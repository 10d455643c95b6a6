model SemiLinearZeroFlow "Two semiLinear equations with the same flow and a shared port value (MLS 3.7.4, semiLinear rule 1): at zero flow (t = 0) they leave the port value s undetermined unless rewritten as s = if x >= 0 then sa else sb; the first is written in the negated form of a connected port"
  parameter Real sa = 100;
  parameter Real sb = 200;
  Real x = time "Flow, zero at the start";
  Real y;
  Real s;
  Real E(start = 0, fixed = true);
equation
  -y = semiLinear(-x, s, sa);
  y = semiLinear(x, s, sb);
  der(E) = y;
end SemiLinearZeroFlow;
