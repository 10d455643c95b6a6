within Versioned;
model Util
  parameter Real gain = 1;
end Util;
