model MissingExpression
  Real x;
equation
  x = ; // error[EP002]
end MissingExpression;
