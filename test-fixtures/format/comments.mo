// A file header comment.
/* A block
   comment that spans lines */
within;
package Comments "Comments everywhere"
// before the first element
  model A // trailing after the header
    Real x /* inside a declaration */ = 1;// trailing, no space
    Real y = 2 +  // a line comment inside an expression
      3;


    Real z;   /* trailing block */ Real w;
    // before a section keyword
  equation
    x = y; // one
    // between equations
       z = w;
    // before end, after the body
  end A;
  /* between classes */

  function f
    input Real u;
    output Real y;
  algorithm
    y := u; /* a */ /* b */
    // last
  end f;
end Comments;
// at the end of the file
