model CallStatement "A call statement of a function without outputs (MLS 12.4.3) runs for its asserts (MLS 8.3.7) and adds no equation, in an initial algorithm and an algorithm; min and max of an empty array are the greatest and the least Real (MLS 10.3.4.1)"
  function checkIncreasing "Asserts that t is strictly increasing"
    input Real t[:];
  protected
    Integer n = size(t, 1);
  algorithm
    if n > 0 then
      for i in 2:n loop
        assert(t[i] > t[i - 1], "not strictly increasing at " + String(i));
      end for;
    end if;
  end checkIncreasing;
  parameter Real table[:] = {0, 1, 2};
  parameter Real none[:] = fill(0.0, 0);
  Real x(start = 1, fixed = true);
  Real y;
initial algorithm
  checkIncreasing(table);
algorithm
  checkIncreasing(none);
  y := min(min(none), 2*time) + max(max(none), -1);
equation
  der(x) = -x;
end CallStatement;
