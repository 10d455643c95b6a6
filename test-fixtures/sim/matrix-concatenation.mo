model MatrixConcatenation "In [a, b; v, w] a vector entry is a column (MLS 10.4.2): [t[1], 0; t, {1, 0}] with t = {1, 2} is the 3x2 matrix [1, 0; 1, 1; 2, 0]"
  parameter Real t[:] = {1, 2};
  parameter Real m[:, 2] = [t[1], 0; t, {1, 0}];
  Real y;
  Real x(start = 0, fixed = true);
equation
  y = m[3, 1] + m[2, 2] + m[1, 2];
  der(x) = size(m, 1);
end MatrixConcatenation;
