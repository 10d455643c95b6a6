model EnumerationConstantTable "An enumeration used only in a package constant's value (a conversion table): its literals are known where the table is read in an algorithm (MLS 4.9.5)"
  type Logic = enumeration(U, X, F0, F1);
  type Bit = enumeration(B0, B1, BX);
  package Tables
    constant Bit toBit[Logic] = {Bit.BX, Bit.BX, Bit.B0, Bit.B1};
    constant Integer weight[Bit] = {0, 1, 7};
  end Tables;
  discrete Logic x(start = Logic.U, fixed = true);
  discrete Integer w(start = 0, fixed = true);
algorithm
  when sample(0.05, 0.5) then
    x := if time < 0.25 then Logic.X elseif time < 0.75 then Logic.F1 else Logic.F0;
    w := Tables.weight[Tables.toBit[x]];
  end when;
end EnumerationConstantTable;
