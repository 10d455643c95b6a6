within MiniLib;
package Sub "A sub-package stored as a directory"
end Sub;
