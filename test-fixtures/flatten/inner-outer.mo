// An `inner outer` element (MLS 5.4): the elements below it that declare
// `outer` see its inner part (`group.channel`, with the modification of the
// declaration), while the local references of its own class, in equations,
// in `connect` and in array sizes, are to its outer part, the
// `inner` of the enclosing instance (`channel` of the top model).
connector Port
  Real level;
  flow Real count;
end Port;

model Channel
  parameter Real gain = 1;
  parameter Integer n = 1;
  Real offset = 0;
  Port p;
equation
  p.level = gain * offset;
end Channel;

model Source
  Port q;
equation
  q.count = -1;
end Source;

model Member
  outer Channel channel;
  Source s;
equation
  connect(s.q, channel.p);
end Member;

model Group
  inner outer Channel channel(gain = 2, n = 3, offset = 3);
  Member a;
  Member b;
  Source s;
  parameter Real g = channel.gain;
  Real seen = channel.p.level;
  Real w[channel.n] = fill(1, channel.n);
equation
  connect(s.q, channel.p);
end Group;

model Top
  inner Channel channel(gain = 5, n = 2, offset = 7);
  Group group;
  Member c;
end Top;
