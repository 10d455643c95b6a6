model UnterminatedComment
  Real x;
  /* this comment never ends // error[EP004]
  Real y;
end UnterminatedComment;
