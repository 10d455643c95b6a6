// Arguments of builtin operators (MLS 3.7, 10.3.1, 15.2, 15.3): types,
// variabilities and constant values they must have.
connector C
  Real e;
  flow Real f;
end C;

model Top
  constant Integer k = 1;
  discrete Real d(start = 0);
  Boolean b = time > 1;
  Real x = sin(time);
  Real a = 1;
  Real m[2, 3] = fill(1, 2, 3);
  C c;
  Real r1 = der(k); // error[ET001]
  Real r2 = der(d); // error[ET001]
  Real r3 = abs(b); // error[ET001]
  Real r4 = sqrt(-4); // error[ET001]
  Real r5 = log(0); // error[ET001]
  Real r6 = acos(2); // error[ET001]
  Integer s1 = size(m, 0); // error[ET001]
  Integer s2 = size(m, 3); // error[ET001]
  Integer s3 = size(m, 2);
  Integer n = cardinality(x); // error[ET001]
  Real i1 = inStream(c.e); // error[ET001]
  Real y1 = delay(x, 1, a); // error[ET001]
  Real y2 = delay(x, 3, 1); // error[ET001]
  Real y3 = delay(x, 0.5, 1);
  Real t = 2.0 * terminal(); // error[ET001]
  Real z = {1, 2} .+ zeros(3); // error[ET001]
equation
  when sample(time, 1) then // error[ET001]
    d = pre(d) + 1;
  end when;
end Top;
