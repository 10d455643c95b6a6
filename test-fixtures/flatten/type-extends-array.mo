// A type whose only base is an array type of a primitive is that array
// type (MLS 4.9, 7.1): `start` modifies its elements, its size comes from
// the base's subscripts, and the type's own functions are still members.
package Q
  type Base = Real[4];
  type Orientation "Quaternion"
    extends Base;
    function equalityConstraint
      input Orientation q1;
      input Orientation q2;
      output Real residue[3];
    algorithm
      residue := q1[1:3] - q2[1:3];
    end equalityConstraint;
  end Orientation;
  type Angle
    extends Real(unit = "rad");
  end Angle;
end Q;

model M
  Q.Orientation q(start = {0, 0, 0, 1});
  Q.Angle phi(start = 1);
  Q.Orientation bad(strat = {0, 0, 0, 1}); // error[ER002]
equation
  der(q) = zeros(4);
  der(phi) = 1;
  bad = q;
end M;
