// Rules on equations (MLS 8.3.1, 8.3.2, 8.3.4, 11.2.1.1, 11.2.2, 12.4.3,
// 4.4.3, 4.4.4): `for` ranges are parameter vectors, branches of an
// if-equation with a time-varying condition have as many equations,
// multi-output calls have enough outputs, functions without outputs are
// not used as values, bindings of parameters are acyclic, a discrete
// Real has no binding equation.
function f3
  input Real u;
  output Real a;
  output Real b;
algorithm
  a := u;
  b := 2 * u;
end f3;

function noResult
  input Real u;
algorithm
end noResult;

model Top
  parameter Real p = 2 * sin(p); // error[ET002]
  parameter Real q1 = q2 + 1; // error[ET002]
  parameter Real q2 = q1 + 1;
  discrete Real dd = 1; // error[ET002]
  Integer y[3] = {1, 2, 3};
  Real x[3];
  Real u, v, w;
  Real g = noResult(1); // error[EF003]
  Real s;
equation
  for i in y loop // error[EF003]
    x[i] = i;
  end for;
  for j in 1 loop // error[EF003]
    s = j;
  end for;
  (u, v, w) = f3(time); // error[EF003]
  if time < 1 then // error[EF003]
    u = 1;
  end if;
end Top;
