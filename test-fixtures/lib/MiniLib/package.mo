within;
package MiniLib "The smallest library the loader tests need"
  package Constants "Declared in package.mo, and listed in package.order"
    constant Real pi = 3.14159265358979;
  end Constants;

  annotation (version = "0.1.0");
end MiniLib;
