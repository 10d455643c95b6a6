; Foldable regions for Modelica 3.6. Editors only fold regions that span
; several lines, so single-line classes and modifiers are left alone.

[
  ; classes, from their prefixes to `end Name`
  (class_definition)
  ; sections
  (public_section)
  (protected_section)
  (equation_section)
  (algorithm_section)
  (external_clause)
  ; structured equations and statements
  (if_equation)
  (elseif_equation_clause)
  (else_equation_clause)
  (if_statement)
  (elseif_statement_clause)
  (else_statement_clause)
  (for_equation)
  (for_statement)
  (when_equation)
  (elsewhen_equation_clause)
  (when_statement)
  (elsewhen_statement_clause)
  (while_statement)
  ; annotations and long modifiers, calls and array literals
  (annotation_clause)
  (class_modification)
  (class_or_inheritance_modification)
  (function_call_args)
  (array_expression)
  (array_comprehension)
  (matrix_expression)
  ; block comments and multi-line strings (HTML documentation)
  (comment)
  (string)
] @fold
