model UnterminatedString
  parameter String s = "no end; // error[EP004]
end UnterminatedString;
