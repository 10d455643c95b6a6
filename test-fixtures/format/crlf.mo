model Crlf
  Real x=1;
equation


  x=2 ;
end Crlf;
