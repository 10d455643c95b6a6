package Misplaced
end Misplaced;
