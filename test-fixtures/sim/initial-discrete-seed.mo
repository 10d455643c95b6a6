// A random generator's state initialized from a seed by a function that
// advances it in a loop (as Modelica.Math.Random.Generators'
// initialState), a number drawn from it by an initial equation, and a
// state initialized to that number (MLS 8.6: at the initialization every
// equation holds together). The initial equation `mu = u` must see the
// drawn number, not the start value of the generator's seed chain.
model InitialDiscreteSeed
  pure function random "Modelica.Math.Random.Generators.Xorshift64star.random"
    input Integer stateIn[2];
    output Real result;
    output Integer stateOut[2];
    external "C" ModelicaRandom_xorshift64star(stateIn, stateOut, result);
  end random;

  function initialState
    input Integer localSeed;
    input Integer globalSeed;
    output Integer state[2];
  protected
    Real r;
  algorithm
    if localSeed == 0 and globalSeed == 0 then
      state := {126247697, globalSeed};
    else
      state := {localSeed, globalSeed};
    end if;
    for i in 1:3 loop
      (r, state) := random(state);
    end for;
  end initialState;

  function draw
    input Integer stateIn[2];
    output Real r;
  protected
    Integer s[2];
  algorithm
    (r, s) := random(stateIn);
  end draw;

  parameter Integer seed(fixed = false);
  discrete Integer state[2];
  discrete Real r;
  Real u;
  Real mu;
initial equation
  seed = 12345;
  pre(state) = initialState(seed, 7);
  r = draw(pre(state));
  mu = u;
equation
  when sample(0.5, 0.5) then
    (r, state) = random(pre(state));
  end when;
  u = 1 + r;
  der(mu) = 0;
  annotation(experiment(StopTime = 1, Interval = 0.25));
end InitialDiscreteSeed;
