// Variability of bindings (MLS 3.8, 4.4.4) and where equations and
// statements may be written (MLS 8.3.5, 8.3.6, 11.2).
model Top
  Real x(start = 1);
  Real v = time;
  parameter Real p = v; // error[ET002]
  constant Real k = p; // error[ET002]
  constant Real none; // error[ET002]
  parameter Real q = 2 * p + size({1, 2}, 1);
  discrete Real y;
equation
  der(x) = -x;
  when x < 0.5 then
    reinit(p, 1); // error[EF003]
    when x < 0.2 then // error[EF003]
      y = 1;
    end when;
  end when;
algorithm
  q := 3; // error[EF003]
  break; // error[EF003]
end Top;
