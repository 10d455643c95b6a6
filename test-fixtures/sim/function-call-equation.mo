model FunctionCallEquation "A function called as an equation runs for its asserts (MLS 12.4.3, MSL's Fluid.Utilities.checkBoundary); a function of a scalar record called with an array of records applies element-wise (MLS 12.4.6); a package record constant given by modifiers only has their value (MLS 4.5)"
  record State
    Real p;
    Real T;
  end State;
  package Data
    record Gas
      String name;
      Real MM;
      Real R_s;
    end Gas;
    constant Gas N2(name = "N2", MM = 0.0280134, R_s = 8.314462618/N2.MM);
  end Data;
  function checkFractions "Asserts that the fractions are not negative and sum to 1"
    input String mediumName;
    input Real X[:];
  algorithm
    for i in 1:size(X, 1) loop
      assert(X[i] >= 0, "negative fraction in " + mediumName);
    end for;
    assert(abs(sum(X) - 1) < 1e-10, "the fractions of " + mediumName + " do not sum to 1");
  end checkFractions;
  function density "rho = p/(R_s T)"
    input State state;
    input Real R_s;
    output Real d;
  algorithm
    d := state.p/(R_s*state.T);
  end density;
  parameter Real X[2] = {0.25, 0.75};
  State states[2](p = {1e5, 2e5*(1 + time)}, each T = 300);
  Real d[2] = density(states, Data.N2.R_s);
  Real m(start = 1, fixed = true);
equation
  checkFractions("air", X);
  der(m) = d[1] - d[2];
end FunctionCallEquation;
