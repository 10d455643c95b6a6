// A limiter on a sum of conditional terms (as SMEE_LoadDump's voltage
// controller limits a sum over its machine's switched phases): the
// limiter's relation has 12 conditional expressions in its operand. The
// sympy target spelled such a relation as the boolean of its operands'
// pieces, 2^12 terms (SMEE_LoadDump's Model() did not return in 300 s).
model NestedConditions
  parameter Real yMax = 1.5;
  Real x[12](each start = 0.1, each fixed = true);
  Real s "a sum of conditional terms";
  Real y "the limited sum";
equation
  s = sum(if x[i] > 0 then x[i] else -2 * x[i] for i in 1:12);
  y = if s > yMax then yMax else s;
  for i in 1:12 loop
    der(x[i]) = -0.1 * i * x[i] + y - 1;
  end for;
end NestedConditions;
