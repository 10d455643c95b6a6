within Modelica.Blocks;
// <- keyword.import
//     ^ module
//              ^ module
//             ^ punctuation.delimiter
//                    ^ punctuation.delimiter
package Examples "Examples"
// <- keyword.type
//      ^ module
//               ^ string.documentation
  extends Modelica.Icons.ExamplesPackage;
//^ keyword
//        ^ module
//                 ^ module
//                       ^ type
  import SI = Modelica.Units.SI;
//^ keyword.import
//       ^ module
//          ^ operator
//            ^ module
//                           ^ module
  import Modelica.Math.*;
//                ^ module
//                    ^ punctuation.special
  import Modelica.Constants.{pi, e};
//                          ^ punctuation.bracket
//                           ^ module
//                               ^ module
//                                ^ punctuation.bracket

  encapsulated partial model Base "Base class"
//^ keyword.modifier
//             ^ keyword.modifier
//                     ^ keyword.type
//                           ^ type.definition
  end Base;
//^ keyword
//    ^ type.definition

  expandable connector Bus
//^ keyword.modifier
//           ^ keyword.type
//                     ^ type.definition
  end Bus;

  operator record Complex
//^ keyword.type
//         ^ keyword.type
//                ^ type.definition
    encapsulated operator function '+'
//               ^ keyword.type
//                        ^ keyword.function
//                                 ^ function
    end '+';
//      ^ function
  end Complex;

  pure function f
//^ keyword.modifier
//     ^ keyword.function
//              ^ function
  end f;
//    ^ function

  impure function g = f;
//^ keyword.modifier
//                ^ function
//                    ^ function

  type Voltage = Real(unit = "V");
//^ keyword.type
//     ^ type.definition
//               ^ type.builtin
//                   ^ punctuation.bracket
//                    ^ property
//                           ^ string
  type Init = enumeration(None "no init", Steady) annotation(Evaluate = true);
//            ^ keyword.type
//                        ^ constant
//                             ^ string.documentation
//                                        ^ constant
//                                                ^ attribute
//                                                           ^ attribute
//                                                                      ^ boolean
  type Any = enumeration(:);
//                       ^ punctuation.special
  connector RealInput = input Real;
//                      ^ keyword.modifier
//                            ^ type.builtin
  function df = der(f, x);
//         ^ function
//              ^ function.builtin
//                  ^ function
//                     ^ variable
  block B
    replaceable model M = Base constrainedby Base(k = 1);
//  ^ keyword.modifier
//                    ^ type.definition
//                             ^ keyword
//                                           ^ type
//                                                ^ property
  public
//^ keyword
    model extends Base(n = 2)
//        ^ keyword
//                ^ type.definition
//                     ^ property
    end Base;
  protected
//^ keyword
  end B;
  class C
//^ keyword.type
  end C;
  annotation(Documentation(info = "<html></html>"));
//^ attribute
//           ^ attribute
//                         ^ property
end Examples;
// <- keyword
//  ^ module
