model ExternalArraysInWhen "A tuple equation (MLS 8.3.1) inside when whose right-hand side calls an external function (MLS 12.9) with an array input and an array output during simulation; the initial equations of discrete variables (MLS 8.6) give pre(state) and r their values at the initial event; the continuous initial equations see those values; two when-equations assigning at the same instant are solved in data-flow order"
  function xorshift64star "One step of xorshift64* (ModelicaRandom) on a state of two 32-bit Integers"
    input Integer stateIn[2];
    output Real result;
    output Integer stateOut[2];
    external "C" ModelicaRandom_xorshift64star(stateIn, stateOut, result);
  end xorshift64star;
  parameter Integer seed = 42;
  discrete Real r;
  discrete Real twice "read from r at the same instant";
  Integer state[2];
  Real m "a state whose initial equation reads r";
initial equation
  m = 10*r;
  pre(state) = {seed, 7};
  r = xorshift64star(pre(state));
  twice = 2*r;
equation
  der(m) = 0;
  when sample(0.1, 0.1) then
    twice = 2*r;
  end when;
  when sample(0.1, 0.1) then
    (r, state) = xorshift64star(pre(state));
  end when;
end ExternalArraysInWhen;
