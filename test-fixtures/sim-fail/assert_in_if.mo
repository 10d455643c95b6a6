// expect: error EX001 line=7 time=0.8 tol=1e-6 message=guarded assert
model AssertInIf "an assert inside an if-equation holds only while its branch is taken"
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
  if time > 0.8 then
    assert(x < 0.7, "guarded assert");
  end if;
  annotation(experiment(StopTime = 1));
end AssertInIf;
