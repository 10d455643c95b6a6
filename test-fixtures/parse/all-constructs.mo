within Causa.Fixtures;
encapsulated package AllConstructs "Every construct of MLS Appendix A"
  import SI = Modelica.Units.SI;
  import Modelica.Constants.*;
  import Modelica.Math.{sin, cos};
  import Modelica.Blocks;

  type Voltage = Real(unit = "V") "A voltage";
  type Vector3 = input Real[3](each unit = "m");
  type Colour = enumeration(red "Red", green, blue) "Colours";
  type Open = enumeration(:);

  partial model Base
    parameter Real k(min = 0) = 1 "Gain";
  end Base;

  expandable connector Bus
  end Bus;

  connector Pin
    Real v;
    flow Real i;
  end Pin;

  connector Fluid
    Real p;
    flow Real m_flow;
    stream Real h_outflow;
  end Fluid;

  operator record Cplx
    Real re, im;
    encapsulated operator '+'
      function add
        input Cplx a, b;
        output Cplx c;
      algorithm
        c := Cplx(a.re + b.re, a.im + b.im);
      end add;
    end '+';
  end Cplx;

  pure function f "A function"
    input Real x;
    input Real y = 2;
    output Real z;
    output Real w;
  protected
    Real t;
  algorithm
    t := x;
    (z, w) := g(t, y = y);
    (z, , w) := h(t);
    for i in 1:3 loop
      t := t + i;
      if t > 10 then
        break;
      elseif t < -1 then
        return;
      else
        t := t * 2;
      end if;
    end for;
    while t > 0 loop
      t := t - 1;
    end while;
    annotation (derivative = fDer, Inline = true, smoothOrder = 2);
  end f;

  impure function ext
    input Real x;
    output Real y;
  external "C" y = ext_c(x, size(x, 1)) annotation (Library = "m", Include = "#include <m.h>");
  end ext;

  operator function op
    input Real a;
    output Real b;
  algorithm
    b := a;
  end op;

  type DF = der(f, x, y);

  block B "A block"
    extends Base(k = 2, final k2 = 3, break k3, break connect(a, b)) annotation (Documentation(info = "x"));
    input Real u;
    output Real y;
    discrete Integer n(start = 0, fixed = true);
    parameter Boolean useX = true annotation (Evaluate = true);
    Real x if useX "conditional";
    Real a[2, :] = [1, 2; 3, 4];
    Real v[3] = {i^2 for i in 1:3};
    Real[2] m = {1, 2} .* {3, 4};
    replaceable Pin p constrainedby Pin "replaceable pin" annotation (choicesAllMatching = true);
    inner Real world;
    outer Real outside;
    redeclare final Real r = break;
    Blocks.Sources.Sine sine(redeclare package Medium = M, redeclare each final replaceable Real q(start = 1) constrainedby Real, each amplitude(start = 1, fixed = false) = 2 "doc");
  initial equation
    x = 0;
  equation
    der(x) = if u > 0 then -x elseif u < 0 then x else 0;
    y = x + (if initial() then 1 else 2) + pure(f(x, 1));
    connect(p, sine.p) annotation (Line(points = {{-10, 0}, {10, 0}}, color = {0, 0, 255}));
    for i in 1:2, j in 1:2 loop
      a[i, j] = v[end - i + 1] + a[i, end];
    end for;
    when sample(0, 0.1) then
      n = pre(n) + 1;
      reinit(x, 0);
    elsewhen time > 1 then
      n = 0;
    end when;
    if useX then
      world = 1;
    else
      world = 2;
    end if;
    assert(x < 1e3, "x too large", AssertionLevel.warning);
    m = (v[1:2]);
    y = (v[1:2:3])[1] + ({1, 2}).x + 'quoted name' + 1.5e-3 + 2. + 3.0E+2;
    y = not true and false or u <= 1 and u >= 0 or u == 1 or u <> 2;
    y = -x^2 + x .^ 2 - x ./ 2 .+ x .- x * x / x;
    y = sum(v[i] for i in 1:3) + integrate(function f(y = 1), 0, 1);
  end B;

  model extends Base(k = 3) "class extension"
    Real z;
  end Base;

  model Outer
    model Inner
      Real q;
    end Inner;
    Inner i;
  end Outer;

  record R
    Real a = 1;
  end R;

  class C
  end C;

  annotation (Documentation(info = "<html>multi
line \"string\"</html>"), version = "1.0");
end AllConstructs;
