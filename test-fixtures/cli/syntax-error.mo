model SyntaxError
  Real x
equation
  x = ;
end SyntaxError;
