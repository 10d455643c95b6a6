// Function restrictions (MLS 12.2).
model Inner
  Real x = 1;
end Inner;

function F // error[EI006]
  input Real u;
  output Real y;
  Real t; // error[EI006]
protected
  input Real w; // error[EI006]
  Inner i; // error[EI006]
algorithm
  u := 2; // error[EF003]
  y := u;
algorithm
  y := 2 * u;
end F;

partial function G
  input Real u;
  output Real y;
end G;

model Top
  Real a = F(1);
  Real b = G(1); // error[EI004]
end Top;
