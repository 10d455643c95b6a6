// Three R-L branches in star with a free star point, fed by a symmetric
// three-phase voltage: the currents sum to zero (Kirchhoff at the star
// point), so one of them is no state and index reduction differentiates
// the constraint, introducing a dummy derivative (`der(i[1])`). The
// base-modelica and dae-modelica targets print it as the variable
// 'der(i[1])'; re-analysing that text must treat it as the original's
// dummy derivative (a tearing variable, outside the local error test), or
// it integrates with other steps (issue #7, session 19). The currents'
// nominal value scales their error test: base-modelica prints it too.
// `di[k] = der(i[k])` is an alias in the printed text, between 'di[k]' and
// the dummy derivative: the dummy derivative must stay the unknown.
model StarInductors
  parameter Real L = 1e-3 "inductance per branch";
  parameter Real R = 0.1 "resistance per branch";
  parameter Real V = 100 "voltage amplitude";
  parameter Real f = 50 "frequency";
  constant Real pi = 3.141592653589793;
  Real i[3](each start = 0, each nominal = 10) "branch currents";
  Real v[3] "branch voltages";
  Real vs "star point voltage";
  Real di[3] "rates of the currents";
initial equation
  i[1] = 0;
  i[2] = 0;
equation
  for k in 1:3 loop
    v[k] = V * sin(2 * pi * f * time - (k - 1) * 2 * pi / 3) - vs;
    v[k] = R * i[k] + L * der(i[k]);
    di[k] = der(i[k]);
  end for;
  i[1] + i[2] + i[3] = 0;
  annotation(experiment(StopTime = 0.1, Interval = 1e-4, Tolerance = 1e-6));
end StarInductors;
