model WhenReadsAlgebraic "A when-equation reading an algebraic variable that depends on a discrete variable another when-equation assigns at the same instant sees the new value: at an event all equations hold at once (MLS 8.6, Appendix B), so b = y uses y = 2 a + 1 with this event's a, while pre(y) is the value before the event"
  discrete Real a(start = 0, fixed = true);
  discrete Real b(start = 0, fixed = true);
  discrete Real c(start = 0, fixed = true) "pre(y): the value before the event";
  Real y "an algebraic of a";
equation
  y = 2*a + 1;
  when sample(0.1, 0.1) then
    b = y;
    c = pre(y);
  end when;
  when sample(0.1, 0.1) then
    a = pre(a) + 1;
  end when;
end WhenReadsAlgebraic;
