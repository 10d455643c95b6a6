model IfEquationDiscrete "An if-equation whose condition is known only during simulation gives a Boolean in every branch: it stays an equation b = if ... for b (MLS 8.3.4), so b is determined and the system is not over-determined"
  Real c;
  Boolean b;
  Real s;
  Real x(start = 0, fixed = true);
equation
  c = time - 0.45;
  if c <= 0 then
    b = false;
    s = 0;
  else
    b = c >= 0.3;
    s = 1;
  end if;
  der(x) = if b then 1 else 0;
end IfEquationDiscrete;
