// `redeclare model extends BaseProperties` at several levels of a package
// hierarchy (the Media pattern): each extension extends the one its own
// declaring package inherits (MLS 7.3.1), not a more derived one.
package Interfaces
  partial package PartialMedium
    constant Integer nX = 1;
    replaceable partial model BaseProperties
      Real p;
      Real T;
    end BaseProperties;
  end PartialMedium;

  partial package PartialPure
    extends PartialMedium;
    redeclare replaceable partial model extends BaseProperties
      Real d;
    equation
      d = p / T;
    end BaseProperties;
  end PartialPure;
end Interfaces;

package Water
  extends Interfaces.PartialPure;
  redeclare model extends BaseProperties
  equation
    p = 1e5;
    T = 300;
  end BaseProperties;
end Water;

model M
  replaceable package Medium = Water;
  Medium.BaseProperties medium;
end M;
