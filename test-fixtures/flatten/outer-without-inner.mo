// An `outer` element without a matching `inner`: an `inner` of its class
// is added at the top of the model with a diagnostic (MLS 5.4); every
// `outer` of that name refers to it, also one in the top model itself and
// one inside the added element. An `outer` of a partial class gets no
// `inner`, and neither do two `outer` ones of different classes.
model Environment
  parameter Real T = 293.15;
  parameter Integer n = 2;
  outer Settings settings;
end Environment;

model Settings
  parameter Boolean fast = true;
end Settings;

partial model Partial
  Real x;
end Partial;

model Wall
  outer Environment env; // warning[EI005]
  outer Partial p; // error[EI005]
  Real T[env.n];
equation
  T = fill(env.T, env.n);
end Wall;

model Other
  Real y;
end Other;

model Mixed
  outer Other env; // error[EI005]
end Mixed;

model Top
  Wall wall1;
  Wall wall2;
  outer Settings settings; // warning[EI005]
  Mixed mixed;
end Top;
