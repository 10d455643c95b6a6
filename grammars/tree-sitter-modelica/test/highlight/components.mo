model Components
  parameter Real k(start = 1, unit = "1") = 2 "Gain";
//^ keyword.modifier
//          ^ type.builtin
//               ^ variable
//                ^ punctuation.bracket
//                 ^ property
//                       ^ operator
//                         ^ number
//                          ^ punctuation.delimiter
//                            ^ property
//                                   ^ string
//                                        ^ operator
//                                            ^ string.documentation
//                                                  ^ punctuation.delimiter
  constant Integer n = 3;
//^ keyword.modifier
//         ^ type.builtin
//                 ^ constant
//                     ^ number
  final parameter Boolean b = true;
//^ keyword.modifier
//                ^ type.builtin
//                        ^ variable
//                            ^ boolean
  discrete String s = "x";
//^ keyword.modifier
//         ^ type.builtin
  flow Modelica.Units.SI.Current i;
//^ keyword.modifier
//     ^ module
//              ^ module
//                    ^ module
//                       ^ type
//                               ^ variable
  stream .Modelica.Units.SI.SpecificEnthalpy h;
//^ keyword.modifier
//       ^ punctuation.delimiter
//                          ^ type
  input Real u[:, 2];
//^ keyword.modifier
//           ^ variable
//            ^ punctuation.bracket
//             ^ punctuation.special
//                 ^ punctuation.bracket
  output StateSelect ss = StateSelect.never;
//^ keyword.modifier
//       ^ type.builtin
//                        ^ variable
//                                    ^ variable.member
  inner outer World world;
//^ keyword.modifier
//      ^ keyword.modifier
//            ^ type
//                  ^ variable
  replaceable Sub sub(each x(start = 0), redeclare package Medium = Water) if n > 1;
//^ keyword.modifier
//            ^ type
//                    ^ keyword.modifier
//                         ^ property
//                           ^ property
//                                       ^ keyword.modifier
//                                                 ^ keyword.type
//                                                         ^ module
//                                                                  ^ type
//                                                                         ^ keyword.conditional
//                                                                            ^ constant
//                                                                              ^ operator
  Sub sub2(final replaceable function f = g, y = break);
//                                    ^ function
//                                        ^ function
//                                           ^ property
//                                               ^ keyword
  extends Base(break z);
//^ keyword
//             ^ keyword
//                   ^ variable
  Real 'quoted var' = 1.5e-3 annotation(Dialog(group = "G"));
//     ^ variable
//                    ^ number.float
//                           ^ attribute
//                                      ^ attribute
//                                             ^ property
equation
  y = k * n + 'quoted var';
//    ^ variable
//        ^ constant
//            ^ variable
end Components;
