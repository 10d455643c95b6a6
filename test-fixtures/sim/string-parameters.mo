model StringParameters "String parameters are known before simulation (MLS 4.5): a String computed by a function, compared and concatenated, selects numeric parameters; a record with a String field gives its numeric fields"
  function substring "As Modelica.Utilities.Strings.substring"
    input String string;
    input Integer startIndex;
    input Integer endIndex;
    output String result;
  external "C" result = ModelicaStrings_substring(string, startIndex, endIndex);
  end substring;
  record Material
    parameter String label = "soft" "Name of the material";
    parameter Real mu = 2 "Permeability";
  end Material;
  model Core
    parameter Material material = Material();
    parameter Real mu = material.mu;
  end Core;
  parameter String vectorGroup = "Dy";
  parameter String c1 = substring(vectorGroup, 1, 1) "D";
  parameter String c2 = substring(vectorGroup, 2, 2) "y";
  parameter String both = c1 + c2;
  parameter Real k = if c1 == "D" then 1 else 3 "1";
  parameter Real m = if both <> "Dy" then 10 else (if c2 < "z" then 0.5 else 7) "0.5";
  Core core(material = Material(label = "hard", mu = 4));
  Core plain;
  Real x(start = 1, fixed = true);
equation
  // der(x) = -(1 * 0.5 * (4 + 2) / 3) x = -x
  der(x) = -k*m*(core.mu + plain.mu)/3*x;
end StringParameters;
