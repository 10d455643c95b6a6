; Indentation for Modelica 3.6 (nvim-treesitter conventions), following the
; layout of the Modelica Standard Library:
;
;   model M
;     Real x;
;   equation
;     der(x) = -x;
;   end M;
;
; The elements and the contents of every section are indented one level
; under the class; the section keywords, `external` and `end` are at the
; level of the class prefixes; continuation lines are indented one level.

[
  ; classes
  (class_definition)
  ; elements that may continue on further lines
  (import_clause)
  (extends_clause)
  (component_element)
  (class_element)
  ; structured equations and statements
  (if_equation)
  (if_statement)
  (for_equation)
  (for_statement)
  (when_equation)
  (when_statement)
  (while_statement)
  ; equations and statements that may continue on further lines
  (simple_equation)
  (connect_equation)
  (call_equation)
  (assignment_statement)
  (multi_assignment_statement)
  (call_statement)
  ; bracketed lists
  (annotation_clause)
  (class_modification)
  (class_or_inheritance_modification)
  (function_call_args)
  (function_partial_application)
  (output_expression_list)
  (array_subscripts)
  (array_expression)
  (array_comprehension)
  (matrix_expression)
] @indent.begin

; A line that starts a section, a branch or the end of a class or loop is
; dedented to the level of the construct it belongs to. (`else` and `elseif`
; of an if-expression are not: they continue the expression.)
[
  "public"
  "protected"
  ")"
  "]"
  "}"
] @indent.branch

[
  (long_class_specifier
    "end" @indent.branch)
  (extends_class_specifier
    "end" @indent.branch)
  (if_equation
    "end" @indent.branch)
  (if_statement
    "end" @indent.branch)
  (for_equation
    "end" @indent.branch)
  (for_statement
    "end" @indent.branch)
  (when_equation
    "end" @indent.branch)
  (when_statement
    "end" @indent.branch)
  (while_statement
    "end" @indent.branch)
  (elseif_equation_clause
    "elseif" @indent.branch)
  (else_equation_clause
    "else" @indent.branch)
  (elseif_statement_clause
    "elseif" @indent.branch)
  (else_statement_clause
    "else" @indent.branch)
  (elsewhen_equation_clause
    "elsewhen" @indent.branch)
  (elsewhen_statement_clause
    "elsewhen" @indent.branch)
]

(equation_section
  [
    "initial"
    "equation"
  ] @indent.branch)

(algorithm_section
  [
    "initial"
    "algorithm"
  ] @indent.branch)

(external_clause
  "external" @indent.branch)

[
  "end"
  ")"
  "]"
  "}"
] @indent.end

[
  (comment)
  (string)
] @indent.auto
