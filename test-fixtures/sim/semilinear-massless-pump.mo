model SemiLinearMasslessPump "A component without storage between two ports (FluidHeatFlow's pump with m = 0): 0 = H_a + H_b + Q with Q = 0 joins the semiLinear chains of both ports (MLS 3.7.4, semiLinear rule 1), so its enthalpy h is determined at zero flow (t = 0)"
  parameter Real h_in = 100 "Upstream enthalpy";
  parameter Real h_out = 300 "Downstream enthalpy";
  Real m_flow = time "Flow a -> b, zero at the start";
  Real ha "Enthalpy at port a";
  Real hb "Enthalpy at port b";
  Real H_a "Enthalpy flow into the pump at a";
  Real H_b "Enthalpy flow into the pump at b";
  Real h "Pump enthalpy";
  Real Q = 0;
  Real E(start = 0, fixed = true);
equation
  // upstream source at a (its port flow is -m_flow)
  -H_a = semiLinear(-m_flow, ha, h_in);
  // pump ports
  H_a = semiLinear(m_flow, ha, h);
  H_b = semiLinear(-m_flow, hb, h);
  0 = H_a + H_b + Q;
  // downstream sink at b
  -H_b = semiLinear(m_flow, hb, h_out);
  der(E) = H_a;
end SemiLinearMasslessPump;
