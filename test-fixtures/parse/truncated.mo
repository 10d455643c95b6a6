model Truncated
  Real x;
equation
  x = 1; // error[EP001]
