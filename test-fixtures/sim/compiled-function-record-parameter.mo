// A parameter bound to a field of a record function's result, first read
// while a function that needs run-time control flow is being compiled (its
// Integer argument specialises the compiled body). The record function
// runs, it is not compiled: the rate is -2 x for kind = 0, so
// x(t) = exp(-2 t).
model CompiledFunctionRecordParameter
  record Device
    Real w;
    Integer kind(start = 0);
  end Device;
  function makeDevice
    input Integer kind;
    input Real w;
    output Device d;
  algorithm
    d.w := w "width";
    d.kind := kind;
  end makeDevice;
  function rate "compiled: the while loop runs on a run-time value"
    input Integer kind;
    input Real w;
    input Real x;
    output Real r;
  protected
    Real s;
  algorithm
    s := abs(x) + 1;
    while s > 1 loop
      s := s / 2;
    end while;
    r := if kind > 0 then -x else -w * x;
  end rate;
  parameter Integer k0 = 0;
  final parameter Device dev = makeDevice(k0, 2);
  Real x(start = 1, fixed = true);
equation
  der(x) = rate(dev.kind, dev.w, x);
  annotation(experiment(StopTime = 1, Interval = 0.1));
end CompiledFunctionRecordParameter;
