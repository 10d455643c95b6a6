package Classes
import Modelica.Constants.pi;
import SI = Modelica.Units.SI;
import Modelica.Math.*;
import Modelica.Math.{sin, cos};
type Angle=Real(final quantity="Angle",unit="rad");
type Colors=enumeration(red "Red",green,blue "Blue");
type Unspecified = enumeration(:);
connector Pin Real v;flow Real i;end Pin;
partial model Base
extends Modelica.Icons.Example(k=2,redeclare package Medium=M);
replaceable package Medium=Modelica.Media.Interfaces.PartialMedium constrainedby Modelica.Media.Interfaces.PartialMedium;
inner outer Real shared;
final parameter Real g=-9.81;
Real v[:,2]=fill(0,3,2);
Real e = -(a+b)*(-c)^2;
Real q = a.b[1].c+.Modelica.Constants.e;
end Base;
model extends Derived(k=3)
Real extra;
end Derived;
function ext "External function"
input Real x;output Real y;
external "C" y=ext_impl(x) annotation(Library="m");
annotation(Inline=true);
end ext;
function pf
  input Real x;
  output Real y;
algorithm
  y:=integrate(function sq(a=2),x);
end pf;
encapsulated operator record Cplx "complex"
  Real re;Real im;
end Cplx;
end Classes;
