model DiscreteInitialChain "The discrete initialization as a chain of equalities (MLS 8.6), as in a StateGraph step: active = true at the start gives local, so pre(newActive) = local and pre(local) = pre(newActive); the step is left at t = 0.5"
  Boolean active;
  Boolean local;
  Boolean newActive;
  Real x(start = 0, fixed = true);
initial equation
  active = true;
  pre(local) = pre(newActive);
equation
  local = pre(newActive);
  active = local;
  newActive = local and time < 0.5;
  der(x) = if active then 1 else 0;
end DiscreteInitialChain;
