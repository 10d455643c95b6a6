function solve "Solve"
// <- keyword.function
//       ^ function
//             ^ string.documentation
  extends Modelica.Icons.Function;
  input Real A[:, :];
//^ keyword.modifier
//           ^ variable.parameter
  input Integer n = size(A, 1);
//              ^ variable.parameter
//                  ^ function.builtin
//                       ^ variable.parameter
  output Real x;
//^ keyword.modifier
//            ^ variable.parameter
protected
  Integer info;
//        ^ variable
algorithm
// <- keyword
  x := A[1, 1] * n;
//^ variable.parameter
//  ^ operator
//     ^ variable.parameter
//               ^ variable.parameter
  (x, info) := helper(A, n);
//^ punctuation.bracket
// ^ variable.parameter
//    ^ variable
//             ^ function.call
  Modelica.Utilities.Streams.print("x");
//^ module
//         ^ module
//                   ^ module
//                           ^ function.call
  y := integrate(function g(a = 1), 0, 1);
//               ^ keyword.function
//                        ^ function
//                          ^ variable.parameter
  while x > 0 loop
//^ keyword.repeat
//            ^ keyword.repeat
    if x < 1 then
      break;
//    ^ keyword.repeat
    end if;
    return;
//  ^ keyword.return
  end while;
//^ keyword.repeat
//    ^ keyword.repeat
  when x > 1 then
  end when;
external "C" x = c_solve(A, size(A, 1)) annotation(Library = "solver");
// <- keyword
//       ^ string.special
//           ^ variable.parameter
//               ^ function.call
//                                      ^ attribute
//                                                 ^ attribute
//                                                           ^ string
end solve;
// <- keyword
//  ^ function
