// A record parameter redeclared without `parameter` stays a parameter (MLS 7.3), and a record
// field bound as a whole takes its size from the bound record (MLS 7.2.3): x = (1 + 2 + 3) t.
record Data
  parameter Real t[:, 2] = [0, 1; 1, 2];
end Data;
record Long
  extends Data(t = [0, 1; 1, 2; 2, 3]);
end Long;
model Inner
  replaceable parameter Data d;
  Real x(start = 0, fixed = true);
equation
  der(x) = sum(d.t[:, 2]);
end Inner;
model Base
  replaceable parameter Data d;
  replaceable Inner inner1;
end Base;
model Mid
  extends Base(redeclare Data d, redeclare Inner inner1(d = d));
end Mid;
model RecordRedeclaredParameter
  parameter Long data;
  Mid m(d = data);
  annotation(experiment(StopTime = 1));
end RecordRedeclaredParameter;
