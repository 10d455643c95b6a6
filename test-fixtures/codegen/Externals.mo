// The external functions of ModelicaRandom and ModelicaFFT that the js
// module implements (codegen's JS_EXTERNALS, the runtime's `_ext`), called
// as Modelica.Math.Random and Modelica.Math.FastFourierTransform call
// them: the three xorshift generators advanced at each sample (their
// Integer states are pairs of 32-bit words), a Real's bits as two
// Integers, and the real DFT of a signal that varies with time. The
// module's values equal causa simulate's to rounding; the random
// sequences are bit-identical.
model Externals
  function xorshift64star
    input Integer stateIn[2];
    output Integer stateOut[2];
    output Real result;
    external "C" ModelicaRandom_xorshift64star(stateIn, stateOut, result);
  end xorshift64star;

  function xorshift128plus
    input Integer stateIn[4];
    output Integer stateOut[4];
    output Real result;
    external "C" ModelicaRandom_xorshift128plus(stateIn, stateOut, result);
  end xorshift128plus;

  function xorshift1024star
    input Integer stateIn[33];
    output Integer stateOut[33];
    output Real result;
    external "C" ModelicaRandom_xorshift1024star(stateIn, stateOut, result);
  end xorshift1024star;

  function convertRealToIntegers
    input Real real;
    output Integer int[2];
    external "C" ModelicaRandom_convertRealToIntegers(real, int);
  end convertRealToIntegers;

  function realFFT
    input Real u[:];
    input Integer nf;
    output Integer info;
    output Real amplitudes[nf];
    output Real phases[nf];
  protected
    Real work[3*size(u, 1) + 2*nf];
    external "C" info = ModelicaFFT_kiss_fftr(u, size(u, 1), work, size(work, 1), amplitudes, phases);
  end realFFT;

  discrete Integer s64[2](start = {123456789, -987654321}, each fixed = true);
  discrete Integer s128[4](start = {-1, 2147483647, -2147483648, 7}, each fixed = true);
  discrete Integer s1024[33](start = {1, -2, 3, -4, 5, -6, 7, -8, 9, -10, 11, -12, 13, -14, 15, -16,
    17, -18, 19, -20, 21, -22, 23, -24, 25, -26, 27, -28, 29, -30, 31, -32, 5}, each fixed = true);
  discrete Real r64(start = 0, fixed = true);
  discrete Real r128(start = 0, fixed = true);
  discrete Real r1024(start = 0, fixed = true);
  discrete Integer bits[2](start = {0, 0}, each fixed = true);
  Integer info;
  Real amplitudes[5];
  Real phases[5];
  Real x(start = 0, fixed = true);
equation
  when sample(0, 0.1) then
    (s64, r64) = xorshift64star(pre(s64));
    (s128, r128) = xorshift128plus(pre(s128));
    (s1024, r1024) = xorshift1024star(pre(s1024));
    bits = convertRealToIntegers(r64);
  end when;
  (info, amplitudes, phases) = realFFT({1 + time, sin(3*time), 2, -time^2, cos(time), 0.5, time, -1}, 5);
  der(x) = r64 + r128 - r1024 + amplitudes[2];
end Externals;
