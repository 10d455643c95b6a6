; Syntax highlighting for Modelica 3.6.
;
; Capture names follow the nvim-treesitter conventions (`@keyword.function`,
; `@function.call`, `@type.definition`, `@variable.member`, ...). Neovim
; falls back from a dotted name to its prefix; `tree-sitter highlight` picks
; the theme entry sharing the most parts with the name (so with the default
; theme `keyword.function` is drawn as `function`, `keyword.type` as
; `keyword`).
;
; Precedence: when several patterns capture the same node, the LAST one wins
; (Neovim, and tree-sitter 0.27 `highlight` and `test`). So every group
; starts with its generic patterns and ends with the specific ones. (Helix
; lets the first pattern win and keeps its own copies of queries.)

; ── Identifiers (generic) ─────────────────────────────────────────────────

[
  (identifier)
  (quoted_identifier)
] @variable

; In `a.b[i].c` the first part is a variable, the later ones its members.
(component_reference
  [
    (identifier)
    (quoted_identifier)
  ] @variable.member)

(component_reference
  .
  [
    (identifier)
    (quoted_identifier)
  ] @variable)

(parenthesized_expression
  member: (_) @variable.member)

; ── Keywords ──────────────────────────────────────────────────────────────

[
  "extends"
  "constrainedby"
  "public"
  "protected"
  "equation"
  "algorithm"
  "initial"
  "external"
  "connect"
  "end"
  "break"
  (break)
] @keyword

[
  "model"
  "block"
  "connector"
  "record"
  "type"
  "package"
  "class"
  "operator"
  "enumeration"
] @keyword.type

"function" @keyword.function

[
  "partial"
  "encapsulated"
  "expandable"
  "pure"
  "impure"
  "redeclare"
  "replaceable"
  "final"
  "each"
  "inner"
  "outer"
  "flow"
  "stream"
  "discrete"
  "parameter"
  "constant"
  "input"
  "output"
] @keyword.modifier

[
  "within"
  "import"
] @keyword.import

[
  "if"
  "then"
  "elseif"
  "else"
  "when"
  "elsewhen"
] @keyword.conditional

[
  "for"
  "in"
  "loop"
  "while"
] @keyword.repeat

"return" @keyword.return

[
  "and"
  "or"
  "not"
] @keyword.operator

(break_statement
  "break" @keyword.repeat)

; `end if`, `end for`, ... belong to their statement.
[
  (if_equation
    "end" @keyword.conditional)
  (if_statement
    "end" @keyword.conditional)
  (when_equation
    "end" @keyword.conditional)
  (when_statement
    "end" @keyword.conditional)
]

[
  (for_equation
    "end" @keyword.repeat)
  (for_statement
    "end" @keyword.repeat)
  (while_statement
    "end" @keyword.repeat)
]

(annotation_clause
  "annotation" @attribute)

; ── Operators and punctuation ─────────────────────────────────────────────

[
  "="
  ":="
  "+"
  "-"
  "*"
  "/"
  "^"
  ".+"
  ".-"
  ".*"
  "./"
  ".^"
  "<"
  "<="
  ">"
  ">="
  "=="
  "<>"
] @operator

[
  "("
  ")"
  "["
  "]"
  "{"
  "}"
] @punctuation.bracket

[
  ","
  ";"
  "."
] @punctuation.delimiter

; `:` alone: a whole dimension (`x[:]`, `Real x[:]`), `enumeration(:)`.
[
  (colon)
  ":"
] @punctuation.special

(range_expression
  ":" @operator)

(import_clause
  ".*" @punctuation.special)

(import_clause
  wildcard: "*" @punctuation.special)

; ── Literals ──────────────────────────────────────────────────────────────

(comment) @comment

(boolean) @boolean

(unsigned_number) @number

((unsigned_number) @number.float
  (#match? @number.float "[.eE]"))

(string) @string

; Description strings document the element they follow (MLS 18).
(description_string
  (string) @string.documentation)

(language_specification
  (string) @string.special)

; ── Types ─────────────────────────────────────────────────────────────────

; The last part of a type name is the type, the other parts its enclosing
; packages.
(type_specifier
  name: (name
    (_) @module))

(type_specifier
  name: (name
    (_) @type .))

; Predefined types (MLS 4.9).
(type_specifier
  .
  name: (name
    .
    (identifier) @type.builtin .)
  (#any-of? @type.builtin
    "Real" "Integer" "Boolean" "String" "StateSelect" "AssertionLevel" "ExternalObject"
    "Clock"))

; ── Class definitions ─────────────────────────────────────────────────────

(long_class_specifier
  name: (_) @type.definition
  end_name: (_) @type.definition)

(extends_class_specifier
  name: (_) @type.definition
  end_name: (_) @type.definition)

(short_class_specifier
  name: (_) @type.definition)

(enumeration_class_specifier
  name: (_) @type.definition)

(der_class_specifier
  name: (_) @type.definition)

(der_class_specifier
  "der" @function.builtin)

(der_class_specifier
  variable: (_) @variable)

(enumeration_literal
  name: (_) @constant)

; Packages name modules, functions name functions, other classes name types.
(class_definition
  prefixes: (class_prefixes
    "package")
  specifier: [
    (long_class_specifier
      name: (_) @module
      end_name: (_) @module)
    (extends_class_specifier
      name: (_) @module
      end_name: (_) @module)
    (short_class_specifier
      name: (_) @module)
  ])

(class_definition
  prefixes: (class_prefixes
    "function")
  specifier: [
    (long_class_specifier
      name: (_) @function
      end_name: (_) @function)
    (extends_class_specifier
      name: (_) @function
      end_name: (_) @function)
    (short_class_specifier
      name: (_) @function)
    (der_class_specifier
      name: (_) @function)
  ])

; `function g = f;`, `function df = der(f, x);`: the base is a function too.
(class_definition
  prefixes: (class_prefixes
    "function")
  specifier: [
    (short_class_specifier
      type: (type_specifier
        name: (name
          (_) @function .)))
    (der_class_specifier
      type: (type_specifier
        name: (name
          (_) @function .)))
  ])

(short_class_definition
  prefixes: (class_prefixes
    "function")
  specifier: (short_class_specifier
    type: (type_specifier
      name: (name
        (_) @function .))))

(short_class_definition
  prefixes: (class_prefixes
    "package")
  specifier: (short_class_specifier
    name: (_) @module))

(short_class_definition
  prefixes: (class_prefixes
    "function")
  specifier: (short_class_specifier
    name: (_) @function))

; ── Within and import ─────────────────────────────────────────────────────

(within_clause
  name: (name
    (_) @module))

(import_clause
  alias: (_) @module)

(import_clause
  name: (name
    (_) @module))

(import_clause
  part: (_) @module)

(import_list
  (_) @module)

; ── Components ────────────────────────────────────────────────────────────

(declaration
  name: (_) @variable)

(component_clause
  prefix: (type_prefix
    "constant")
  component: (component_declaration
    declaration: (declaration
      name: (_) @constant)))

; Inputs and outputs of a function are its parameters.
(class_definition
  prefixes: (class_prefixes
    "function")
  specifier: (_
    (component_element
      clause: (component_clause
        prefix: (type_prefix
          [
            "input"
            "output"
          ])
        component: (component_declaration
          declaration: (declaration
            name: (_) @variable.parameter))))))

(class_definition
  prefixes: (class_prefixes
    "function")
  specifier: (_
    (public_section
      (component_element
        clause: (component_clause
          prefix: (type_prefix
            [
              "input"
              "output"
            ])
          component: (component_declaration
            declaration: (declaration
              name: (_) @variable.parameter)))))))

(for_index
  name: (_) @variable)

(inheritance_modification
  name: (_) @variable)

; Modifiers: `Real x(start = 0, unit = "m")`, `Foo foo(k = 2)`.
(element_modification
  name: (name
    (_) @property))

; The names directly inside an annotation are annotations themselves.
(annotation_clause
  modification: (class_modification
    (element_modification
      name: (name
        (_) @attribute))))

; ── Functions ─────────────────────────────────────────────────────────────

; The called function is the last part of the reference; the parts before it
; name the enclosing packages (or, rarely, a component).
[
  (function_call
    function: (component_reference
      [
        (identifier)
        (quoted_identifier)
      ] @module))
  (call_equation
    function: (component_reference
      [
        (identifier)
        (quoted_identifier)
      ] @module))
  (call_statement
    function: (component_reference
      [
        (identifier)
        (quoted_identifier)
      ] @module))
  (multi_assignment_statement
    function: (component_reference
      [
        (identifier)
        (quoted_identifier)
      ] @module))
]

[
  (function_call
    function: (component_reference
      [
        (identifier)
        (quoted_identifier)
      ] @function.call .))
  (call_equation
    function: (component_reference
      [
        (identifier)
        (quoted_identifier)
      ] @function.call .))
  (call_statement
    function: (component_reference
      [
        (identifier)
        (quoted_identifier)
      ] @function.call .))
  (multi_assignment_statement
    function: (component_reference
      [
        (identifier)
        (quoted_identifier)
      ] @function.call .))
]

(external_function_call
  function: (_) @function.call)

(external_function_call
  output: (component_reference
    .
    (_) @variable.parameter))

(function_partial_application
  function: (type_specifier
    name: (name
      (_) @module)))

(function_partial_application
  function: (type_specifier
    name: (name
      (_) @function .)))

(named_argument
  name: (_) @variable.parameter)

; ── Builtins ──────────────────────────────────────────────────────────────

; `end` inside subscripts stands for the size of that dimension.
(end_expression
  "end" @constant.builtin)

; `der`, `initial` and `pure` are reserved words used as function names.
(builtin_function) @function.builtin

; Built-in functions and operators (MLS 3.7, 8.3, 10.3, 16, 17) that are
; spelled as ordinary identifiers.
([
  (function_call
    function: (component_reference
      .
      (identifier) @function.builtin .))
  (call_equation
    function: (component_reference
      .
      (identifier) @function.builtin .))
  (call_statement
    function: (component_reference
      .
      (identifier) @function.builtin .))
  (multi_assignment_statement
    function: (component_reference
      .
      (identifier) @function.builtin .))
]
  (#any-of? @function.builtin
    ; numeric and conversion functions (3.7.1)
    "abs" "sign" "sqrt" "Integer" "String"
    ; event-triggering mathematical functions (3.7.2)
    "div" "mod" "rem" "ceil" "floor" "integer"
    ; elementary functions (3.7.3)
    "sin" "cos" "tan" "asin" "acos" "atan" "atan2" "sinh" "cosh" "tanh" "exp" "log"
    "log10"
    ; derivative and special purpose operators (3.7.4)
    "delay" "cardinality" "homotopy" "semiLinear" "inStream" "actualStream"
    "spatialDistribution" "getInstanceName"
    ; event-related operators (3.7.5)
    "noEvent" "smooth" "sample" "pre" "edge" "change" "reinit" "terminal"
    ; assert and terminate (8.3.7, 8.3.8)
    "assert" "terminate"
    ; array functions (10.3)
    "ndims" "size" "scalar" "vector" "matrix" "identity" "diagonal" "zeros" "ones" "fill"
    "linspace" "min" "max" "sum" "product" "transpose" "outerProduct" "symmetric" "cross"
    "skew" "cat" "array"
    ; synchronous language elements (16)
    "Clock" "previous" "hold" "subSample" "superSample" "shiftSample" "backSample"
    "noClock" "interval" "firstTick"
    ; state machines (17)
    "transition" "initialState" "activeState" "ticksInState" "timeInState"))

; `Connections.branch(a, b)` etc. (MLS 9.4).
((component_reference
  .
  (identifier) @module.builtin
  .
  (identifier) @function.builtin .)
  (#eq? @module.builtin "Connections")
  (#any-of? @function.builtin
    "branch" "root" "potentialRoot" "isRoot" "rooted" "uniqueRoot" "uniqueRootIndices"))

; The built-in variable `time` (MLS 3.6.7).
((component_reference
  .
  (identifier) @variable.builtin .)
  (#eq? @variable.builtin "time"))
