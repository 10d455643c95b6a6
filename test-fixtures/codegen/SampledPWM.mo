// A pulse-width modulated buck converter, the structure of MSL's
// PowerConverters ChopperBuckBoost_DutyCycle reduced to its events: the
// Boolean `sampleTrigger = sample(0, 1/f)` (MSL's DiscreteBlock) is true
// at each sample instant only (MLS 16.5.1, 3.7.5: false again after the
// event iteration there), where the `when` samples the duty cycle and
// restarts the sawtooth; the relation `saw < duty` generates events
// (MLS 8.5): the Boolean `fire` (a discrete equation) and the inductor's
// voltage (a continuous equation that reads the relation itself) switch
// at its located crossing, the relation keeping its value from the last
// event in between.
model SampledPWM
  parameter Real f = 50 "switching frequency";
  parameter Real Vin = 10 "input voltage";
  parameter Real L = 0.02 "inductance";
  parameter Real C = 0.002 "capacitance";
  parameter Real R = 2 "load resistance";
  Boolean sampleTrigger "true at the sample instants only";
  discrete Real duty(start = 0) "the sampled duty cycle";
  discrete Real T0(start = 0) "start of the sawtooth's period";
  discrete Integer n(start = 0) "sample instants";
  Real saw "the sawtooth, 0 .. 1 per period";
  Boolean fire "the switch is closed";
  Real iL(start = 0, fixed = true) "inductor current";
  Real vC(start = 0, fixed = true) "output voltage";
equation
  sampleTrigger = sample(0, 1/f);
  when sampleTrigger then
    duty = min(0.8, 0.2 + 0.05*pre(n));
    T0 = time;
    n = pre(n) + 1;
  end when;
  saw = (time - T0)*f;
  fire = saw < duty;
  L*der(iL) = (if saw < duty then Vin else 0) - vC;
  C*der(vC) = iL - vC/R;
  annotation(experiment(StopTime = 0.5, Interval = 0.001));
end SampledPWM;
