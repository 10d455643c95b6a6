// A degenerate motion's branch divides by zero (Modelica.Blocks.Sources.
// KinematicPTP2: `sdd_max = 0` when the distance is zero, else its
// inverse, and `Ta = sqrt(1/sdd_max)` in the other branch): sympy folds
// the untaken branch's 1/0 to zoo, and a relation on Ta (the event
// `time < Ta`) must still evaluate as the native code does.
model ZeroDivisionBranch
  parameter Real q_begin = 0;
  parameter Real q_end = 2;
  parameter Real qdd_max = 1;
  Real inv;
  Real sdd_max;
  Real Ta;
  Real v(start = 0, fixed = true);
equation
  inv = abs(q_end - q_begin)/qdd_max;
  if inv <= 1e-15 then
    sdd_max = 0;
    Ta = 0;
  else
    sdd_max = 1/inv;
    Ta = sqrt(1/sdd_max);
  end if;
  der(v) = if time < Ta + Ta then sdd_max else -sdd_max;
end ZeroDivisionBranch;
