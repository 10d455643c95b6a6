// Every builtin the expression printers translate, with explicitly solved
// algebraics, an input, time, a constant and conditions under noEvent
// (no events): each target's right-hand side at random points equals the
// native evaluation.
model Functions
  constant Real c = 0.75;
  parameter Real a = 0.3;
  parameter Real b = -1.7;
  input Real w(start = 0.2);
  Real x1(start = 0.4, fixed = true);
  Real x2(start = -0.6, fixed = true);
  Real x3(start = 1.2, fixed = true);
  Real y1;
  Real y2;
equation
  y1 = atan2(x1, x2) + asin(0.9*tanh(x3)) + acos(0.5*sin(x1*x2));
  y2 = sinh(a*x1) + cosh(b*x2) - tan(0.3*x3) + atan(x3 - w) + log10(1 + x3^2);
  der(x1) = y1 - c*x2 + noEvent(sign(x2))*sqrt(abs(x3)) + min(x1, w) - max(x2, b);
  der(x2) = exp(-x1^2) + log(2 + cos(x3)) + noEvent(floor(2.5*x1)) - noEvent(ceil(b*x3))
            + noEvent(if x1 > x2 and not x3 < 0 then y2 else -y2) + 0.1*time;
  der(x3) = y1*y2 - a*x3^3 + (if noEvent(x1 >= w or x2 <= b) then 1 else 2);
end Functions;
