// expect: error EX001 line=9 time=0.5 tol=1e-6 message=div of 1 and 0
model DivZeroAfterEvent "a when-equation sets the divisor to zero at t = 0.5"
  discrete Real k(start = 1, fixed = true);
  Real x(start = 0, fixed = true);
equation
  when time >= 0.5 then
    k = 0;
  end when;
  der(x) = 1 / k;
end DivZeroAfterEvent;
