package Solo "A top-level package stored as a single file"
  model Part
    Real v;
  equation
    v = 1;
  end Part;
end Solo;
