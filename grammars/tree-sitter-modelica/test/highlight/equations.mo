model Equations
  Real x[3];
initial equation
// <- keyword
//      ^ keyword
  x = zeros(3);
//    ^ function.builtin
equation
// <- keyword
  der(x[1]) = -x[end] ^ 2 + 1.0;
//^ function.builtin
//    ^ variable
//               ^ constant.builtin
//            ^ operator
//                    ^ operator
//                          ^ number.float
  connect(a.p, b.n) annotation(Line(points = {{0, 0}, {1, 1}}));
//^ keyword
//        ^ variable
//          ^ variable.member
//             ^ variable
//               ^ variable.member
//                  ^ attribute
//                             ^ attribute
//                                  ^ property
//                                           ^ punctuation.bracket
  y = Modelica.Math.sin(time) .* f(x, scale = 2);
//    ^ module
//             ^ module
//                  ^ function.call
//                      ^ variable.builtin
//                            ^ operator
//                               ^ function.call
//                                    ^ variable.parameter
  z = if a and not b or c then 1 elseif d then 2 else 3;
//    ^ keyword.conditional
//         ^ keyword.operator
//             ^ keyword.operator
//                   ^ keyword.operator
//                        ^ keyword.conditional
//                               ^ keyword.conditional
//                                               ^ keyword.conditional
  r = {i for i in 1:2:10};
//       ^ keyword.repeat
//             ^ keyword.repeat
//                 ^ operator
//                   ^ operator
  m = [1, 2; 3, 4] "matrix";
//    ^ punctuation.bracket
//         ^ punctuation.delimiter
//                 ^ string.documentation
  for i in 1:3 loop
//^ keyword.repeat
//    ^ variable
//      ^ keyword.repeat
//             ^ keyword.repeat
    x[i] = i;
//    ^ variable
  end for;
//^ keyword.repeat
//    ^ keyword.repeat
  if initial() then
//^ keyword.conditional
//   ^ function.builtin
  elseif b <> c then
//^ keyword.conditional
//         ^ operator
  else
//^ keyword.conditional
  end if;
//^ keyword.conditional
//    ^ keyword.conditional
  when sample(0, 0.1) then
//^ keyword.conditional
//     ^ function.builtin
    reinit(x[1], pre(x[2]));
//  ^ function.builtin
//               ^ function.builtin
    assert(x[1] > 0, "positive", AssertionLevel.warning);
//  ^ function.builtin
//                   ^ string
//                               ^ variable
//                                              ^ variable.member
  elsewhen edge(c) then
//^ keyword.conditional
//         ^ function.builtin
    Connections.root(frame);
//  ^ module.builtin
//              ^ function.builtin
  end when;
//^ keyword.conditional
//    ^ keyword.conditional
  // comment
//   ^ comment
  y = pure(g(x)) /* block */;
//    ^ function.builtin
//         ^ function.call
//                  ^ comment
end Equations;
