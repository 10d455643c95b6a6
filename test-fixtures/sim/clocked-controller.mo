// A sampled PI controller on a first-order plant (MLS 16): the error is
// sampled every T = 0.1 s, the integral uses previous() and interval(),
// the actuator is held between ticks, and a sub-sampled monitor (every
// third tick) accumulates the control signal.
//
// Reference (exact, ticks t_k = k T): e_k = 1 - x(t_k), I_k = I_{k-1} +
// T e_k (I_{-1} = 0), ud_k = Kp e_k + Ki I_k; on [t_k, t_{k+1})
// u = ud_k and x(t) = x_k exp(-a (t - t_k)) + ud_k / a (1 - exp(-a (t - t_k)));
// slow_j = ud_{3j}, acc_j = acc_{j-1} + slow_j.
model ClockedController
  parameter Real T = 0.1;
  parameter Real a = 1, Kp = 2, Ki = 1;
  Real x(start = 0, fixed = true) "plant state";
  Real u "actuator, held";
  Clock c = Clock(T);
  Real e(start = 0) "sampled error";
  Real I(start = 0) "integral of the error";
  Real ud(start = 0) "control signal";
  Real slow(start = 0) "the control signal at every third tick";
  Real acc(start = 0) "sum of the sub-sampled control signal";
equation
  e = sample(1 - x, c);
  I = previous(I) + interval(e)*e;
  ud = Kp*e + Ki*I;
  u = hold(ud);
  der(x) = -a*x + u;
  slow = subSample(ud, 3);
  acc = previous(acc) + slow;
end ClockedController;
