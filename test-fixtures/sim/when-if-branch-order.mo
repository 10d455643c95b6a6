// An if-equation inside when whose branches assign the same variables in
// different orders (MLS 8.3.5.1: the same set of left-hand sides in every
// branch): one conditional assignment per variable. Ticks at 0.05, 0.25
// count a up, 0.45, 0.65 count b up by 10, 0.85, 1.05 count a down.
model WhenIfBranchOrder
  discrete Real a(start = 0, fixed = true);
  discrete Real b(start = 0, fixed = true);
equation
  when sample(0.05, 0.2) then
    if time < 0.3 then
      a = pre(a) + 1;
      b = pre(b);
    elseif time < 0.7 then
      b = pre(b) + 10;
      a = pre(a);
    else
      b = pre(b);
      a = pre(a) - 1;
    end if;
  end when;
  annotation(experiment(StopTime = 1.2, Interval = 0.1));
end WhenIfBranchOrder;
