model Described "A description of two lines
that holds */ and // and \"quotes\"; with no states"
  Real y;
  discrete Integer n(start = 0, fixed = true);
equation
  y = sin(time);
  when sample(0, 0.1) then
    n = pre(n) + 1;
  end when;
end Described;
