// expect: error EX001 line=11 time=4.06 tol=0.05 message=event
// gap: the bounces accumulate at t = 4.06 as pairs of events of one crossing; below 1e-6 s apart the ball leaves the floor and returns within one step and falls through (fewer than 200 events of one crossing within 1e-6 of the span)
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
