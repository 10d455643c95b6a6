; Scopes, definitions and references for Modelica 3.6.
;
; Every class is a scope (MLS 5.3: lookup goes from the innermost class
; outwards), and so are the loops and reductions that introduce iteration
; variables (MLS 8.3.2, 10.4.1.1). A class's own name is recorded inside
; its scope: tree-sitter has no node that spans only a class body.

; ── Scopes ────────────────────────────────────────────────────────────────

(class_definition) @local.scope

[
  (for_equation)
  (for_statement)
  (array_comprehension)
] @local.scope

; Reductions: `sum(x[i] for i in 1:n)`.
(function_call_args
  indices: (_)) @local.scope

; ── Definitions ───────────────────────────────────────────────────────────

; Components (MLS 4.4).
(declaration
  name: (_) @local.definition)

; Classes (MLS 4.5).
(long_class_specifier
  name: (_) @local.definition)

(extends_class_specifier
  name: (_) @local.definition)

(short_class_specifier
  name: (_) @local.definition)

(enumeration_class_specifier
  name: (_) @local.definition)

(der_class_specifier
  name: (_) @local.definition)

(enumeration_literal
  name: (_) @local.definition)

; Iteration variables.
(for_index
  name: (_) @local.definition)

; `import SI = Modelica.Units.SI;` (MLS 13.2.1). Qualified imports are left
; out: the kind of their last part (package, function, constant) is unknown.
(import_clause
  alias: (_) @local.definition)

; ── References ────────────────────────────────────────────────────────────

; Only the first part of a reference is looked up in the enclosing scopes;
; the later parts are members of it.
(component_reference
  .
  [
    (identifier)
    (quoted_identifier)
  ] @local.reference)

(type_specifier
  !global
  name: (name
    .
    (_) @local.reference))
