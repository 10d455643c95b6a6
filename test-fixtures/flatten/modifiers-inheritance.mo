// MLS 7.1, 7.2: extends with modifiers, outer modifiers win, arrays of
// components with per-element and `each` modifiers, structural parameters.
package P
  constant Real g = 9.81;
  type Length = Real(unit = "m");
  partial model Base
    parameter Integer n = 2;
    parameter Real k = 1;
    Length x[n](each start = 0);
  end Base;
  model Child
    extends Base(k = 3, n = 3);
    Real y = k*g;
  equation
    for i in 1:n loop
      der(x[i]) = -k*x[i];
    end for;
  end Child;
end P;

model Top
  P.Child c(k = 5);
  P.Child cs[2](k = {1, 2}, each n = 1);
  parameter Boolean use = false;
  P.Child off if use;
end Top;
