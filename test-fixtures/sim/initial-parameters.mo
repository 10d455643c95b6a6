model InitialParameters "Parameters computed at initialization (fixed = false, MLS 8.6): from known values (a, b by a function with two array outputs, s and k from them), from the initial state (p, a Real solved with the states; q, a Boolean set by an explicit initial equation), and a parameter whose binding reads one of them (r); fixed = true on an algebraic variable is the initial equation v = start (w)"
  function two
    input Integer n;
    output Real a[n];
    output Real b[n];
  algorithm
    for i in 1:n loop
      a[i] := i;
      b[i] := 2*i;
    end for;
  end two;
  function sumup
    input Real a[:];
    input Real b[size(a, 1)];
    output Real s;
    output Real k[size(a, 1)];
  algorithm
    s := sum(a) + sum(b);
    k := a .* b;
  end sumup;
  parameter Integer n = 2;
  parameter Real a[n](each fixed = false);
  parameter Real b[n](each fixed = false);
  parameter Real s(fixed = false) "9";
  parameter Real k[n](each fixed = false) "{2, 8}";
  parameter Real p(fixed = false, start = 1) "p*p = 4 x(0): 2";
  parameter Boolean q(fixed = false) "x(0) > 0.5: true";
  parameter Real r = 3*p "6";
  Real x(start = 1, fixed = true);
  Real v(start = 0.5, fixed = true);
  Real w(start = 4, fixed = true) "w = 2 y(0): y(0) = 2";
  Real y;
initial equation
  (a, b) = two(n);
  (s, k) = sumup(a, b);
  p*p = 4*x;
  q = x > 0.5;
equation
  // x = exp(-t); v = 0.5 + (q ? 1 : 0)*(p + r + k[2] - s)*t = 0.5 + 7 t
  der(x) = -s/9*x + k[2] - 8;
  der(v) = if q then p + r + k[2] - s else 0;
  w = 2*y;
  der(y) = -y;
end InitialParameters;
