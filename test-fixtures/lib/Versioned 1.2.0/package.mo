within;
package Versioned "A top-level package in a version-suffixed directory"
  annotation (version = "1.2.0");
end Versioned;
