// Array dimensions given by an enumeration or Boolean type (MLS 10.1),
// ranges of enumeration literals (MLS 10.4.1.1), and sizes deduced from the
// shape of a binding whose values are not known yet (`[:, 2]`).
type Logic = enumeration('U', 'X', '0', '1');

model Top
  constant Logic values[:] = Logic.'U':Logic.'1';
  constant Integer table[Logic, Logic] = [1, 2, 3, 4; 2, 2, 3, 4; 3, 3, 3, 4; 4, 4, 4, 4];
  parameter Real a;
  parameter Real b = 2 * a;
  parameter Real tab[:, 2] = [a, 1; b / 2, 2; -a, 3];
  parameter Boolean linear = false;
  parameter Real used[:, 2] = if linear then [0, 0; 1, 1] else tab;
  Boolean flags[Boolean];
  Integer y;
  Logic l;
equation
  y = table[Logic.'X', Logic.'1'];
  l = values[3];
  flags = {false, true};
end Top;
