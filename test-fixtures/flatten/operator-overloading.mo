// Operator overloading (MLS 14): binary and unary operators on operator
// records become calls of the operator functions (MLS 14.4, 14.5), a Real
// operand is converted by a 'constructor' function when the operator
// takes the record there (MLS 14.4 item 3), constructor calls resolve to
// the matching 'constructor' function (MLS 14.2), arrays of records are
// operated on element by element (MLS 14.4 item 4, MLS 10.6), `sum` adds
// with '+' (MLS 10.3.4.1), `String` uses 'String' (MLS 14.3), an alias
// by short class definition has its base class's operators, and a scalar
// function of records called with an array is applied element-wise
// (MLS 12.4.6).
operator record Cplx "A complex number"
  Real re;
  Real im;
  encapsulated operator 'constructor'
    function fromReal
      import Cplx;
      input Real re;
      input Real im = 0;
      output Cplx result(re = re, im = im);
    algorithm
    end fromReal;
  end 'constructor';
  encapsulated operator function '0'
    import Cplx;
    output Cplx result(re = 0, im = 0);
  algorithm
  end '0';
  encapsulated operator '-'
    function negate
      import Cplx;
      input Cplx a;
      output Cplx b;
    algorithm
      b := Cplx(-a.re, -a.im);
    end negate;
    function subtract
      import Cplx;
      input Cplx a;
      input Cplx b;
      output Cplx c;
    algorithm
      c := Cplx(a.re - b.re, a.im - b.im);
    end subtract;
  end '-';
  encapsulated operator function '+'
    import Cplx;
    input Cplx a;
    input Cplx b;
    output Cplx c;
  algorithm
    c := Cplx(a.re + b.re, a.im + b.im);
  end '+';
  encapsulated operator '*'
    function multiply
      import Cplx;
      input Cplx a;
      input Cplx b;
      output Cplx c;
    algorithm
      c := Cplx(a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re);
    end multiply;
    function dot
      import Cplx;
      input Cplx a[:];
      input Cplx b[size(a, 1)];
      output Cplx c;
    algorithm
      c := Cplx(0);
      for i in 1:size(a, 1) loop
        c := c + a[i] * b[i];
      end for;
    end dot;
  end '*';
  encapsulated operator function '=='
    import Cplx;
    input Cplx a;
    input Cplx b;
    output Boolean r;
  algorithm
    r := a.re == b.re and a.im == b.im;
  end '==';
  encapsulated operator function 'String'
    import Cplx;
    input Cplx a;
    input String j = "j";
    output String s;
  algorithm
    s := String(a.re) + "+" + String(a.im) + j;
  end 'String';
end Cplx;

operator record Voltage = Cplx(re(unit = "V"), im(unit = "V"));

function absC "A scalar function of a record, called with an array (MLS 12.4.6)"
  input Cplx c;
  output Real a;
algorithm
  a := sqrt(c.re ^ 2 + c.im ^ 2);
end absC;

function scale "Element-wise on arrays of unknown size: a comprehension"
  input Cplx a[:];
  input Real k;
  output Cplx b[size(a, 1)];
algorithm
  b := k * a;
end scale;

model Top
  parameter Cplx z = Cplx(1, 2);
  Voltage v;
  Cplx i;
  Cplx w = -i + v * 2;
  Cplx p[2];
  Cplx q[2];
  Cplx s = sum(p);
  Cplx d = p * q;
  Boolean same = v == i;
  String text = String(i, j = "i");
  Cplx r[2] = scale(p, 3);
  Cplx n[2] = -p;
  Real mag[2] = absC(p);
equation
  v = z * i;
  i = Cplx(time);
  p = {Cplx(1, time), i};
  q = 2 * p - p;
end Top;
