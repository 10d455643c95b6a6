model QuaternionSpin "A frame spinning about z at the rate w, oriented by a unit quaternion: four candidate states and the constraint Q*Q = 1, so index reduction makes one component a dummy; it must be Q[4], the one that is not 0 at the start, Q = {0, 0, sin(w t/2), cos(w t/2)}"
  parameter Real w = 1;
  Real Q[4](start = {0, 0, 0, 1});
  Real omega[3] "Angular velocity from the quaternion's derivative";
initial equation
  Q[1] = 0;
  Q[2] = 0;
  Q[3] = 0;
equation
  omega = 2 * {Q[4] * der(Q[1]) + Q[3] * der(Q[2]) - Q[2] * der(Q[3]) - Q[1] * der(Q[4]),
    -Q[3] * der(Q[1]) + Q[4] * der(Q[2]) + Q[1] * der(Q[3]) - Q[2] * der(Q[4]),
    Q[2] * der(Q[1]) - Q[1] * der(Q[2]) + Q[4] * der(Q[3]) - Q[3] * der(Q[4])};
  omega = {0, 0, w};
  0 = Q * Q - 1;
end QuaternionSpin;
