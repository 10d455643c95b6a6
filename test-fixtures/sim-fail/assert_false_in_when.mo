// expect: error EX001 line=7 time=0.25 tol=1e-6 message=stop here
model AssertFalseInWhen "assert(false) inside a when-equation at t = 0.25"
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
  when time >= 0.25 then
    assert(false, "stop here");
  end when;
end AssertFalseInWhen;
