// Record constants of a package built by their modifiers and the fields'
// defaults (MLS 12.6 record constructors, 5.3 lookup of package
// constants), a modifier referring to an earlier field of the same
// constant, an array of them indexed before the field access, and the
// field of every element (`gases[:].MM`, `gases[i].MM` in a function,
// MLS 10.6.1), and an array of record constants built element-wise from
// `each` and array modifiers (MLS 7.2.5).
package Data
  record DataRecord
    String name;
    Real MM;
    Real R_s;
    Real Tlimit = 1000;
  end DataRecord;
  constant Real R = 8.314;
  constant DataRecord H2O(name = "H2O", MM = 0.018, R_s = R / H2O.MM);
  constant DataRecord N2(name = "N2", MM = 0.028, R_s = R / N2.MM, Tlimit = 500);
  constant DataRecord gases[2] = {H2O, N2};
  constant DataRecord pair[2](each name = "x", MM = {1, 2}, each R_s = 0);
  function totalMM
    input Real w[2];
    output Real m = 0;
  algorithm
    for i in 1:2 loop
      m := m + w[i] * gases[i].MM;
    end for;
  end totalMM;
end Data;

model Top
  Real r = Data.H2O.R_s;
  Real mm = Data.gases[2].MM;
  Real limit = Data.gases[1].Tlimit + Data.N2.Tlimit;
  Real masses[2] = Data.gases[:].MM;
  Real pm = Data.pair[2].MM + Data.pair[1].Tlimit;
  Real m = Data.totalMM({time, 1});
end Top;
