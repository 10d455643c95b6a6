// A when-statement with a vector condition fires on the edge of each
// element (MLS 8.3.5.1): `change(x) and not initial()` becomes true in
// the event iteration after the initialization while `initial()`, the
// other element, was true just before. x takes pre(auxn), so it is 1
// at the initialization and 3 right after it; the clause then schedules
// the change of y for t = 0.3 (Digital's inertial delay).
model WhenVectorEdges
  Integer src = 3;
  Integer auxn(start = 1, fixed = true);
  Integer x;
  Integer y(start = 1, fixed = true);
  Integer yaux(start = 1, fixed = true);
  Integer lh;
  discrete Real t_next;
equation
  auxn = src;
  x = pre(auxn);
algorithm
  when {initial(), change(x) and not initial()} then
    lh := if x == 1 then 0 else -1;
    t_next := time + (if lh == 0 then 0 else 0.3);
    if lh == 0 then
      yaux := x;
    end if;
  elsewhen time >= t_next then
    yaux := x;
  end when;
  y := yaux;
end WhenVectorEdges;
