// expect: ok line=7 time=0.4 tol=1e-6 message=reached 0.4
model TerminateWhen "terminate() ends the run normally when x reaches 0.4"
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
  when x >= 0.4 then
    terminate("reached 0.4");
  end when;
end TerminateWhen;
