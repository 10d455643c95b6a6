// Discrete-time variables (MLS 3.8.4, 8.3.4, 8.6): a thermostat whose
// Boolean `heating` is a discrete equation with hysteresis through
// pre(heating), an Integer `starts` counted in a `when`, and a continuous
// temperature that reads the discrete. Targets without the feature
// `discrete` refuse it (EC001).
model Thermostat
  parameter Real Tenv = 10 "ambient temperature";
  parameter Real a = 0.5 "heat loss rate";
  parameter Real q = 8 "heating power";
  parameter Real Ton = 18 "heating switches on below";
  parameter Real Toff = 22 "heating switches off above";
  Real T(start = 19, fixed = true);
  Real P "heat flow";
  Boolean heating(start = false);
  discrete Integer starts(start = 0);
equation
  heating = if pre(heating) then T < Toff else T < Ton;
  P = if heating then q else 0;
  der(T) = P - a*(T - Tenv);
  when heating then
    starts = pre(starts) + 1;
  end when;
  annotation(experiment(StopTime = 10, Interval = 0.05));
end Thermostat;
