within MiniLib;
function Extra "Not listed in package.order"
  input Real u;
  output Real y;
algorithm
  y := 2 * u;
end Extra;
