model OuterFunctionDefaults "A function of an outer component whose short definition binds an input to the inner instance's parameter (MultiBody's world.gravityAcceleration): the call takes that value, der(v) = -2 v"
  function decay
    input Real x;
    input Real gain = 1;
    output Real y;
  algorithm
    y := -gain * x;
  end decay;
  model World
    parameter Real g = 1;
    function rate = decay(gain = g);
  end World;
  model Body
    outer World world;
    Real v(start = 1, fixed = true);
  equation
    der(v) = world.rate(v);
  end Body;
  inner World world(g = 2);
  Body body;
end OuterFunctionDefaults;
