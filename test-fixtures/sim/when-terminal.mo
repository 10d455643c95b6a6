model WhenTerminal "terminal() is true at the end of a successful simulation (MLS 3.7.5): a when terminal() clause runs once, at the stop time, after the last step"
  Real x(start = 1, fixed = true);
  discrete Real y(start = 0, fixed = true) "x at the end";
  discrete Integer n(start = 0, fixed = true) "how often the clause ran";
equation
  der(x) = -x;
  when terminal() then
    y = x;
    n = pre(n) + 1;
  end when;
end WhenTerminal;
