// MLS 2.3.3: keywords are reserved; none can name a component.
model ReservedWord
  Real equation; // error[EP001]
  // FIXME: error recovery reads `equation` as the section keyword, so the
  // next declaration is reported too.
  Real x; // error[EP001]
end ReservedWord;
