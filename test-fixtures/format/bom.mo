model Bom
Real x;
end Bom;
