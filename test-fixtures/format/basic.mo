within Lib.Sub;
model   Basic"A model, badly laid out"
parameter Real k=2  "gain";Real x(start=1,fixed=true);
  Real y ;
protected
     Real z[2,3];
equation
der(x)=-k*x+y^2;y=if x>0 then x else -x;
 z={{1,2,3},{4,5,6}};
end Basic;
