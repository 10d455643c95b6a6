// MLS 15.2: inStream of two and three connected stream connectors.
connector Port
  Real p;
  flow Real m_flow;
  stream Real h;
end Port;

model Source
  Port port;
  parameter Real h0 = 1;
equation
  port.h = h0;
  port.p = 1;
end Source;

model Sink
  Port port;
  Real hin = inStream(port.h);
  Real ha = actualStream(port.h);
equation
  port.h = 0;
  port.m_flow = 1;
end Sink;

model System
  Source s;
  Sink a, b;
equation
  connect(s.port, a.port);
  connect(s.port, b.port);
end System;
