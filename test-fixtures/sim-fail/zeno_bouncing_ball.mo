// expect: error EX001 line=10 time=4.06 tol=0.05 message=event
model ZenoBouncingBall "a bouncing ball with restitution 0.8 accumulates events at t = 4.06"
  parameter Real e = 0.8;
  parameter Real g = 9.81;
  Real h(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
equation
  der(h) = v;
  der(v) = -g;
  when h <= 0 then
    reinit(v, -e * pre(v));
  end when;
  annotation(experiment(StopTime = 10));
end ZenoBouncingBall;
