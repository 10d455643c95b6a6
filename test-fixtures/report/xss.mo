// Model text that would run script if a report or webview did not escape it:
// a quoted identifier, descriptions and a unit with markup.
model '<img src=x onerror=alert(1)>' "<script>alert('model')</script>"
  parameter Real k(unit = "<b onmouseover=alert(2)>") = 2 "<script>alert('k')</script> & \"quotes\"";
  Real '<svg onload=alert(3)>'(start = 1, fixed = true) "</figcaption><script>alert(4)</script>";
equation
  der('<svg onload=alert(3)>') = -k*'<svg onload=alert(3)>';
end '<img src=x onerror=alert(1)>';
