within MiniLib;
package Single "A package stored in one file"
  model Inner
    Real x(start = 1);
  equation
    der(x) = -x;
  end Inner;
end Single;
