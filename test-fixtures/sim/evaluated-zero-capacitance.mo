// MLS 18.3: a parameter with `annotation(Evaluate = true)` is fixed at
// translation, and so is a `final` binding of it (MLS 7.2.6). With
// `C0 = 0` the junction's capacitance `c = smooth(1, Cj*(1 + v^2))` is 0,
// so `c*der(v)` vanishes and `v` is no state: `i = g*v` with the source
// current `i = sin(time)` gives `v = sin(time)/g` (an algebraic variable;
// keeping `der(v)` made the iteration matrix singular at time 0, as the
// transistors of Electrical.Analog.Examples.HeatingNPN_NORGate). The
// state `x` with `der(x) = -x` stays: `x = exp(-time)`.
model EvaluatedZeroCapacitance
  model Junction
    parameter Real Cj = 1 "Capacitance";
    parameter Real g = 2 "Conductance";
    Real v(start = 0.3);
    Real i;
    Real c;
  equation
    c = smooth(1, Cj*(1 + v^2));
    i = g*v + c*der(v);
  end Junction;
  parameter Real C0 = 0 annotation(Evaluate = true);
  Junction j(final Cj = C0);
  Real x(start = 1, fixed = true);
equation
  j.i = sin(time);
  der(x) = -x;
end EvaluatedZeroCapacitance;
