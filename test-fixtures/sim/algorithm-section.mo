model AlgorithmSection "Algorithm sections: assignments in order, an if-statement, and a when-statement with pre"
  Real x(start = 0, fixed = true);
  Real y;
  Real z;
  discrete Integer k(start = 0);
algorithm
  y := 2*time;
  if y > 1 then
    z := y - 1;
  else
    z := 0;
  end if;
  z := z + 1;
algorithm
  when sample(0, 0.25) then
    k := k + 1;
  end when;
equation
  der(x) = y;
end AlgorithmSection;
