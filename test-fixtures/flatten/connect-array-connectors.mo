// A primitive array connector is an array of scalar connectors: connecting
// it to an array of structured components pairs element k with element k
// (MLS 9.1); slices and single elements select elements. A connector
// two components down (`sensors.s[3].y`) is no `connect` argument.
connector RealOutput = output Real;
connector RealInput = input Real;

block Sensor
  RealOutput y;
equation
  y = time;
end Sensor;

block Sensors
  parameter Integer m = 3;
  Sensor s[m];
  RealOutput y[m];
equation
  connect(s.y, y);
end Sensors;

block Sum2
  RealInput u[2];
  RealOutput y;
equation
  y = u[1] + u[2];
end Sum2;

model M
  Sensors sensors;
  Sum2 sum;
  Sum2 first;
  RealOutput out[2];
equation
  connect(sensors.y[2:3], sum.u);
  connect(sensors.y[1], first.u[1]);
  connect(sensors.s[3].y, first.u[2]); // error[EF001] (two components down, MLS 9.1)
  connect(sensors.y[{1, 3}], out);
  connect(sensors.y, sum.u); // error[EF001]
end M;
