model FunctionForRuntimeBound "A for loop whose range ends at a value known only during simulation, indexing an array with its iterator (MLS 11.2.2), is compiled"
  function headSum "The sum of the first min(integer(u), size(w, 1)) elements of w"
    input Real w[:];
    input Real u;
    output Real s;
  protected
    Integer n = min(integer(u), size(w, 1));
  algorithm
    s := 0;
    for i in 1:n loop
      s := s + w[i];
    end for;
  end headSum;
  parameter Real w[5] = {1, 2, 3, 4, 5};
  Real x(start = 1, fixed = true);
  Real s;
equation
  s = headSum(w, 0.5 + 10 * time);
  der(x) = -x;
end FunctionForRuntimeBound;
