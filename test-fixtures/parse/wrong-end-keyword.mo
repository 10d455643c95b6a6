model WrongEnd
  Real x;
equation
  if x > 1 then
    x = 1;
  end for; // error[EP001]
end WrongEnd;
