// An oscillator x1 and a position x2 tied to it by x2 = 2 x1: with
// der(x2) in the equations the constraint between two differentiated
// variables makes the DAE index 2, so index reduction (Pantelides, dummy
// derivatives) differentiates it once and keeps one of the positions as
// a state; the other's derivative becomes a dummy. The fixed starts of
// x1 and v1 hold whichever is selected (an initial equation solved by
// Newton for a dummy). Solution: x1 = cos(t), v1 = -sin(t),
// x2 = 2 cos(t), v2 = -2 sin(t).
model CoupledPositions
  Real x1(start = 1, fixed = true);
  Real v1(start = 0, fixed = true);
  Real x2(start = 0);
  Real v2;
equation
  der(x1) = v1;
  der(v1) = -x1;
  der(x2) = v2;
  x2 = 2*x1;
end CoupledPositions;
