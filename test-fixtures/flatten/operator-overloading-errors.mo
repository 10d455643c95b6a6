// Operators on operator records that no operator function matches
// (MLS 14.4 item 5, 14.5 item 4) and a constructor call that no
// 'constructor' function matches (MLS 14.2 item 3).
operator record Pair
  Real a;
  Real b;
  encapsulated operator 'constructor'
    function fromReals
      import Pair;
      input Real a;
      input Real b;
      output Pair p(a = a, b = b);
    algorithm
    end fromReals;
  end 'constructor';
  encapsulated operator function '+'
    import Pair;
    input Pair x;
    input Pair y;
    output Pair z;
  algorithm
    z := Pair(x.a + y.a, x.b + y.b);
  end '+';
end Pair;

model Top
  Pair p = Pair(1, 2);
  Pair q = p * p; // error[ET001]
  Pair r = Pair(true); // error[ET001]
  Pair s = p + 1; // error[ET001]
  Pair t = -p; // error[ET001]
end Top;
