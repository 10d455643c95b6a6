model RecordOutputPartial "A function's record output with a field left unassigned: the other fields are read (MLS 12.4.4); an algorithm assigns a record whole and then one field"
  record Calc
    Real a;
    Real b;
    Real c "assigned only when the flag is set";
  end Calc;
  function calc
    input Real x;
    input Boolean flag;
    output Calc out;
  algorithm
    out.a := 2*x;
    out.b := x + 1;
    if flag then
      out.c := 10*x;
    end if;
  end calc;
  parameter Real p = 3;
  final parameter Calc c2 = calc(p, false);
  Calc v;
  Real y;
algorithm
  v := calc(p, true);
  v.b := v.a + time;
  y := v.b*c2.a;
end RecordOutputPartial;
