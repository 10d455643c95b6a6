// expect: ok line=7 time=1 tol=1e-9 message=does not run
model WhenTerminalWarns "a when terminal() clause does not run (the end-of-simulation event is not supported yet): the run says so at the clause and goes on to the stop time, instead of leaving its body silently unexecuted"
  Real x(start = 1, fixed = true);
  discrete Real y(start = 0, fixed = true);
equation
  der(x) = -x;
  when terminal() then
    y = x;
  end when;
  annotation(experiment(StopTime = 1));
end WhenTerminalWarns;
