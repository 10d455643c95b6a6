// Structural parameters bound to calls of pure functions are evaluated at
// compile time (MLS 12.4, 4.5): loops, while, if, recursion, record and
// array locals, slices, multiple outputs and default inputs.
function nBase "Recursive, with if"
  input Integer m = 3;
  output Integer n;
algorithm
  if mod(m, 2) == 0 then
    if m == 2 then
      n := 1;
    else
      n := 2*nBase(integer(m/2));
    end if;
  else
    n := 1;
  end if;
end nBase;

function evens "An array output filled in a loop"
  input Integer m;
  output Integer idx[div(m, 2)];
protected
  Integer k = 0;
algorithm
  for i in 1:m loop
    if mod(i, 2) == 0 then
      k := k + 1;
      idx[k] := i;
    end if;
  end for;
end evens;

function countDown "while and break; two outputs"
  input Integer n;
  output Integer steps = 0;
  output Integer last;
protected
  Integer i = n;
algorithm
  while true loop
    i := i - 1;
    steps := steps + 1;
    if i <= 1 then
      break;
    end if;
  end while;
  last := i;
end countDown;

function rows "A slice of a matrix local"
  input Real t[:, :];
  output Real c[size(t, 1)];
algorithm
  c := t[:, 2];
end rows;

function impureCount
  input Integer n;
  output Integer m;
external "C" m = count(n);
end impureCount;

model M
  parameter Integer m = 6;
  parameter Integer base = nBase(m);
  final parameter Integer idx[:] = evens(m);
  parameter Real table[:, :] = fill(0.0, 0, 2);
  Real x[base];
  Real y[size(idx, 1)];
  Real z[integer(sum(rows([1, 2; 3, 4])))] = ones(6);
  Real w[countDown(5)];
  Real u = 1 if nBase() == 1;
  Real v[impureCount(2)]; // error[EI002]
equation
  x = ones(base);
  y = ones(size(idx, 1));
  w = ones(4);
end M;
