model ControlFlow
  parameter Integer n=3;
  Real x[n];
  Real y;
  Boolean b;
  discrete Real d;
equation
  for i in 1:n loop x[i]=i*time; end for;
  if time>0.5 then y=1; elseif time>0.25 and
     b then y=2; else y=3; end if;
  when sample(0,0.1) then d=pre(d)+1; elsewhen initial() then d=0; end when;
  b = time > 0.1;
  connect(a.p,b.n);
algorithm
  while y<10 loop y:=y+1; if y>5 then break; end if; end while;
  for i in 1:n loop
  for j in 1:i loop
  x[j]:=x[j]+1;
  end for;
  end for;
  (a,b):=f(x,y);
  assert(y>0,"y must be positive");
  return;
end ControlFlow;
