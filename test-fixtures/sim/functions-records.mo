model FunctionsRecords "Functions with algorithms, records, matrices and several outputs, inlined by the DAE phase"
  record Frame
    Real T[2, 2];
    Real w;
  end Frame;
  function rot "A rotation matrix"
    input Real a;
    output Real T[2, 2];
  algorithm
    T := [cos(a), -sin(a); sin(a), cos(a)];
  end rot;
  function positiveSquares "Sum and count of the squares of the positive elements"
    input Real v[:];
    output Real s;
    output Real n;
  algorithm
    s := 0;
    n := 0;
    for i in 1:size(v, 1) loop
      if v[i] > 0 then
        s := s + v[i]^2;
        n := n + 1;
      end if;
    end for;
  end positiveSquares;
  function frameOf
    input Real a;
    input Real w;
    output Frame F;
  algorithm
    F := Frame(T = rot(a), w = w);
  end frameOf;
  Real x(start = 1, fixed = true);
  Real p[2];
  Frame F;
  Real s;
  Real n;
equation
  der(x) = -x;
  F = frameOf(time, 2*x);
  p = F.T*{1, 0};
  (s, n) = positiveSquares({x, -x, 2*x});
end FunctionsRecords;
