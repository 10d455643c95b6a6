within MiniLib.Sub;
model B
  extends A(k = 3);
end B;
