// MLS 2.3.1: a quoted identifier holds at least one character.
model EmptyQuotedName
  Real ''; // error[EP001]
  Real 'a b';
end EmptyQuotedName;
