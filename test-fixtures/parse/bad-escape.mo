model BadEscape
  parameter String s = "tab\tok, \q is not an escape"; // error[EP004]
  parameter String t = "quote \" backslash \\ question \? bell \a";
end BadEscape;
