model IntegerTooLarge
  constant Integer n = 99999999999999999999999; // error[EP004]
  constant Real r = 1e400; // error[EP004]
end IntegerTooLarge;
