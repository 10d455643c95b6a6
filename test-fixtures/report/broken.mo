// A model that fails to flatten: the report still says what happened.
model Broken "refers to a variable that does not exist"
  Real x(start = 1, fixed = true);
equation
  der(x) = -y;
end Broken;
