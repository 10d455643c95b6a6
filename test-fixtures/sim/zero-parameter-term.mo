// Two capacitors, C at an inner node and Cp at the pin, joined by a
// series resistance R (a calculated parameter that is 0) and charged by a
// source V through Rs. With R = 0 the term i*R is dropped before
// matching: the inner node is the pin (vi = vp), the capacitors are in
// parallel and i follows from the node balance instead of a division by R
// (0/0 at the start). der(vi) = (V - vi)/(Rs*(C + Cp)), vi(0) = 0:
// vi(t) = 1 - exp(-2 t), i = C*der(vi) = 0.5 exp(-2 t).
model ZeroParameterTerm
  parameter Real R0 = 0 "series resistance given";
  final parameter Real R = 3 * R0 "series resistance used";
  parameter Real Rs = 0.5 "source resistance";
  parameter Real C = 0.25;
  parameter Real Cp = 0.75;
  parameter Real V = 1;
  Real vi(start = 0, fixed = true) "inner node";
  Real vp(start = 0) "pin";
  Real i "from the pin to the inner node";
  Real is "from the source to the pin";
equation
  i * R = vp - vi;
  is = (V - vp) / Rs;
  Cp * der(vp) = is - i;
  C * der(vi) = i;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end ZeroParameterTerm;
