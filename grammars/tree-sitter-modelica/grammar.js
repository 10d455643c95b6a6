/**
 * @file Modelica 3.6 grammar for tree-sitter, written from the Modelica
 * Language Specification 3.6, Appendix A (concrete syntax) and chapter 2
 * (lexical structure). Rule names follow the specification's productions
 * (with `-` written as `_`); productions that only exist to encode precedence
 * are hidden (`_name`) unless they carry an operator.
 * @license MIT OR Apache-2.0
 */

/// <reference types="tree-sitter-cli/dsl" />
// @ts-check

/** One or more `rule` separated by `sep`. */
function sep1(rule, sep) {
  return seq(rule, repeat(seq(sep, rule)));
}

/**
 * `sep1(rule, sep)` with its first `n` items written out: a list of up to
 * `n` items needs no `repeat` helper node, only item `n + 1` starts one.
 * The language and the visible tree are the same as `sep1`'s; the parser
 * does fewer reductions and a tree cursor steps over fewer hidden nodes
 * (parse speed, issue 2: most arrays, names and modifications are short).
 */
function sep1Short(rule, sep, n) {
  let tail = repeat(seq(sep, rule));
  for (let i = 1; i < n; i++) {
    tail = optional(seq(sep, rule, tail));
  }
  return seq(rule, tail);
}

/** Zero or more `rule` separated by commas. */
function commaSep1(rule) {
  return sep1(rule, ',');
}

/**
 * The MLS `composition` production, inlined into the class specifiers
 * because it may be empty: elements, then sections, then the external clause
 * and the class annotation.
 */
function composition($) {
  return seq(
    repeat($._element_item),
    repeat(choice(
      $.public_section,
      $.protected_section,
      $.equation_section,
      $.algorithm_section,
    )),
    optional(field('external', $.external_clause)),
    optional(seq(field('annotation', $.annotation_clause), ';')),
  );
}

/** The MLS `description` production: [description-string] [annotation-clause]. */
function description($) {
  return seq(
    optional(field('description', $.description_string)),
    optional(field('annotation', $.annotation_clause)),
  );
}

module.exports = grammar({
  name: 'modelica',

  word: $ => $.identifier,

  // MLS 2.3.3: keywords are reserved and can never be identifiers. (`der`,
  // `initial` and `pure` appear as their own tokens where they are allowed.)
  reserved: {
    global: _ => [
      'algorithm', 'and', 'annotation', 'block', 'break', 'class', 'connect',
      'connector', 'constant', 'constrainedby', 'der', 'discrete', 'each',
      'else', 'elseif', 'elsewhen', 'encapsulated', 'end', 'enumeration',
      'equation', 'expandable', 'extends', 'external', 'false', 'final',
      'flow', 'for', 'function', 'if', 'import', 'impure', 'in', 'initial',
      'inner', 'input', 'loop', 'model', 'not', 'operator', 'or', 'outer',
      'output', 'package', 'parameter', 'partial', 'protected', 'public',
      'pure', 'record', 'redeclare', 'replaceable', 'return', 'stream',
      'then', 'true', 'type', 'when', 'while', 'within',
    ],
  },

  extras: $ => [/\s/, /\uFEFF/, $.comment],

  // Precedence-only and choice-only productions are inlined so the parser
  // does no unit reductions for them (parse speed, issue 2).
  inline: $ => [
    $._expression,
    $._simple_expression,
    $._logical_expression,
    $._logical_term,
    $._logical_factor,
    $._relation,
    $._arithmetic_expression,
    $._term,
    $._factor,
    $._primary,
    $._subscript,
    $._function_argument,
    $._modification_expression,
    $._argument,
    $._element,
    $._element_item,
    $._equation,
    $._statement,
    $._class_specifier,
    $._ident,
    $._element_prefix,
  ],


  rules: {
    // ── A.2.1 Stored definition ──────────────────────────────────────────
    stored_definition: $ => seq(
      optional(field('within', $.within_clause)),
      repeat(seq(
        optional(field('final', 'final')),
        field('class', $.class_definition),
        ';',
      )),
    ),

    within_clause: $ => seq('within', optional(field('name', $.name)), ';'),

    // ── A.2.2 Class definition ───────────────────────────────────────────
    class_definition: $ => seq(
      optional(field('encapsulated', 'encapsulated')),
      field('prefixes', $.class_prefixes),
      field('specifier', $._class_specifier),
    ),

    class_prefixes: $ => seq(
      optional('partial'),
      choice(
        'class',
        'model',
        seq(optional('operator'), 'record'),
        'block',
        seq(optional('expandable'), 'connector'),
        'type',
        'package',
        seq(optional(choice('pure', 'impure')), optional('operator'), 'function'),
        'operator',
      ),
    ),

    _class_specifier: $ => choice(
      $.long_class_specifier,
      $.extends_class_specifier,
      $.short_class_specifier,
      $.enumeration_class_specifier,
      $.der_class_specifier,
    ),

    long_class_specifier: $ => seq(
      field('name', $._ident),
      optional(field('description', $.description_string)),
      composition($),
      'end',
      field('end_name', $._ident),
    ),

    extends_class_specifier: $ => seq(
      'extends',
      field('name', $._ident),
      optional(field('modification', $.class_modification)),
      optional(field('description', $.description_string)),
      composition($),
      'end',
      field('end_name', $._ident),
    ),

    short_class_specifier: $ => seq(
      field('name', $._ident),
      '=',
      optional(field('base_prefix', choice('input', 'output'))),
      field('type', $.type_specifier),
      optional(field('subscripts', $.array_subscripts)),
      optional(field('modification', $.class_modification)),
      description($),
    ),

    enumeration_class_specifier: $ => seq(
      field('name', $._ident),
      '=',
      'enumeration',
      '(',
      optional(choice(
        commaSep1(field('literal', $.enumeration_literal)),
        field('unspecified', ':'),
      )),
      ')',
      description($),
    ),

    der_class_specifier: $ => seq(
      field('name', $._ident),
      '=',
      'der',
      '(',
      field('type', $.type_specifier),
      ',',
      commaSep1(field('variable', $._ident)),
      ')',
      description($),
    ),

    enumeration_literal: $ => seq(field('name', $._ident), description($)),

    public_section: $ => seq('public', repeat($._element_item)),
    protected_section: $ => seq('protected', repeat($._element_item)),

    external_clause: $ => seq(
      'external',
      optional(field('language', $.language_specification)),
      optional(field('call', $.external_function_call)),
      optional(field('annotation', $.annotation_clause)),
      ';',
    ),

    language_specification: $ => $.string,

    external_function_call: $ => seq(
      optional(seq(field('output', $.component_reference), '=')),
      field('function', $._ident),
      '(',
      optional(field('arguments', $.expression_list)),
      ')',
    ),

    _element_item: $ => seq($._element, ';'),

    _element: $ => choice(
      $.import_clause,
      $.extends_clause,
      $.class_element,
      $.component_element,
    ),

    class_element: $ => seq(
      repeat($._element_prefix),
      choice(
        field('definition', $.class_definition),
        seq(
          field('replaceable', 'replaceable'),
          field('definition', $.class_definition),
          optional(seq(
            field('constraint', $.constraining_clause),
            description($),
          )),
        ),
      ),
    ),

    component_element: $ => seq(
      repeat($._element_prefix),
      choice(
        field('clause', $.component_clause),
        seq(
          field('replaceable', 'replaceable'),
          field('clause', $.component_clause),
          optional(seq(
            field('constraint', $.constraining_clause),
            description($),
          )),
        ),
      ),
    ),

    _element_prefix: $ => choice(
      field('redeclare', 'redeclare'),
      field('final', 'final'),
      field('inner', 'inner'),
      field('outer', 'outer'),
    ),

    import_clause: $ => seq(
      'import',
      choice(
        seq(field('alias', $._ident), '=', field('name', $.name)),
        seq(
          sep1(field('part', $._ident), '.'),
          optional(choice(
            field('wildcard', '.*'),
            seq('.', field('wildcard', '*')),
            seq('.', '{', field('imports', $.import_list), '}'),
          )),
        ),
      ),
      description($),
    ),

    import_list: $ => commaSep1($._ident),

    // ── A.2.3 Extends ────────────────────────────────────────────────────
    extends_clause: $ => seq(
      'extends',
      field('type', $.type_specifier),
      optional(field('modification', $.class_or_inheritance_modification)),
      optional(field('annotation', $.annotation_clause)),
    ),

    constraining_clause: $ => seq(
      'constrainedby',
      field('type', $.type_specifier),
      optional(field('modification', $.class_modification)),
    ),

    class_or_inheritance_modification: $ => seq(
      '(',
      optional(commaSep1(choice($._argument, $.inheritance_modification))),
      ')',
    ),

    inheritance_modification: $ => seq(
      'break',
      choice(field('connect', $.connect_equation), field('name', $._ident)),
    ),

    // ── A.2.4 Component clause ───────────────────────────────────────────
    component_clause: $ => seq(
      optional(field('prefix', $.type_prefix)),
      field('type', $.type_specifier),
      optional(field('subscripts', $.array_subscripts)),
      commaSep1(field('component', $.component_declaration)),
    ),

    type_prefix: $ => choice(
      seq(
        choice('flow', 'stream'),
        optional(choice('discrete', 'parameter', 'constant')),
        optional(choice('input', 'output')),
      ),
      seq(
        choice('discrete', 'parameter', 'constant'),
        optional(choice('input', 'output')),
      ),
      choice('input', 'output'),
    ),

    component_declaration: $ => seq(
      field('declaration', $.declaration),
      optional(field('condition', $.condition_attribute)),
      description($),
    ),

    condition_attribute: $ => seq('if', field('condition', $._expression)),

    declaration: $ => seq(
      field('name', $._ident),
      optional(field('subscripts', $.array_subscripts)),
      optional(field('modification', $.modification)),
    ),

    // ── A.2.5 Modification ───────────────────────────────────────────────
    modification: $ => choice(
      seq(
        field('class_modification', $.class_modification),
        optional(seq('=', field('value', $._modification_expression))),
      ),
      seq('=', field('value', $._modification_expression)),
      seq(':=', field('value', $._modification_expression)),
    ),

    _modification_expression: $ => choice($._expression, $.break),

    break: _ => 'break',

    class_modification: $ => seq(
      '(',
      optional(sep1Short($._argument, ',', 3)),
      ')',
    ),

    _argument: $ => choice(
      $.element_modification,
      $.element_replaceable,
      $.element_redeclaration,
    ),

    element_modification: $ => seq(
      optional(field('each', 'each')),
      optional(field('final', 'final')),
      field('name', $.name),
      optional(field('modification', $.modification)),
      optional(field('description', $.description_string)),
    ),

    element_redeclaration: $ => seq(
      'redeclare',
      optional(field('each', 'each')),
      optional(field('final', 'final')),
      choice(
        field('class', $.short_class_definition),
        field('component', $.component_clause1),
        seq(
          field('replaceable', 'replaceable'),
          choice(
            field('class', $.short_class_definition),
            field('component', $.component_clause1),
          ),
          optional(field('constraint', $.constraining_clause)),
        ),
      ),
    ),

    element_replaceable: $ => seq(
      optional(field('each', 'each')),
      optional(field('final', 'final')),
      'replaceable',
      choice(
        field('class', $.short_class_definition),
        field('component', $.component_clause1),
      ),
      optional(field('constraint', $.constraining_clause)),
    ),

    component_clause1: $ => seq(
      optional(field('prefix', $.type_prefix)),
      field('type', $.type_specifier),
      field('component', $.component_declaration1),
    ),

    component_declaration1: $ => seq(
      field('declaration', $.declaration),
      description($),
    ),

    short_class_definition: $ => seq(
      field('prefixes', $.class_prefixes),
      field('specifier', choice(
        $.short_class_specifier,
        $.enumeration_class_specifier,
      )),
    ),

    // ── A.2.6 Equations ──────────────────────────────────────────────────
    equation_section: $ => prec.left(seq(
      optional(field('initial', 'initial')),
      'equation',
      repeat(seq($._equation, ';')),
    )),

    algorithm_section: $ => seq(
      optional(field('initial', 'initial')),
      'algorithm',
      repeat(seq($._statement, ';')),
    ),

    _equation: $ => choice(
      $.simple_equation,
      $.if_equation,
      $.for_equation,
      $.connect_equation,
      $.when_equation,
      $.call_equation,
    ),

    simple_equation: $ => seq(
      field('left', $._simple_expression),
      '=',
      field('right', $._expression),
      description($),
    ),

    call_equation: $ => seq(
      field('function', $.component_reference),
      field('arguments', $.function_call_args),
      description($),
    ),

    _statement: $ => choice(
      $.assignment_statement,
      $.call_statement,
      $.multi_assignment_statement,
      $.break_statement,
      $.return_statement,
      $.if_statement,
      $.for_statement,
      $.while_statement,
      $.when_statement,
    ),

    assignment_statement: $ => seq(
      field('target', $.component_reference),
      ':=',
      field('value', $._expression),
      description($),
    ),

    call_statement: $ => seq(
      field('function', $.component_reference),
      field('arguments', $.function_call_args),
      description($),
    ),

    multi_assignment_statement: $ => seq(
      field('targets', $.output_expression_list),
      ':=',
      field('function', $.component_reference),
      field('arguments', $.function_call_args),
      description($),
    ),

    break_statement: $ => seq('break', description($)),
    return_statement: $ => seq('return', description($)),

    if_equation: $ => seq(
      'if', field('condition', $._expression), 'then',
      repeat(seq($._equation, ';')),
      repeat(field('elseif', $.elseif_equation_clause)),
      optional(field('else', $.else_equation_clause)),
      'end', 'if',
      description($),
    ),

    elseif_equation_clause: $ => prec.left(seq(
      'elseif', field('condition', $._expression), 'then',
      repeat(seq($._equation, ';')),
    )),

    else_equation_clause: $ => prec.left(seq('else', repeat(seq($._equation, ';')))),

    if_statement: $ => seq(
      'if', field('condition', $._expression), 'then',
      repeat(seq($._statement, ';')),
      repeat(field('elseif', $.elseif_statement_clause)),
      optional(field('else', $.else_statement_clause)),
      'end', 'if',
      description($),
    ),

    elseif_statement_clause: $ => seq(
      'elseif', field('condition', $._expression), 'then',
      repeat(seq($._statement, ';')),
    ),

    else_statement_clause: $ => seq('else', repeat(seq($._statement, ';'))),

    for_equation: $ => seq(
      'for', field('indices', $.for_indices), 'loop',
      repeat(seq($._equation, ';')),
      'end', 'for',
      description($),
    ),

    for_statement: $ => seq(
      'for', field('indices', $.for_indices), 'loop',
      repeat(seq($._statement, ';')),
      'end', 'for',
      description($),
    ),

    for_indices: $ => commaSep1($.for_index),

    for_index: $ => seq(
      field('name', $._ident),
      optional(seq('in', field('range', $._expression))),
    ),

    while_statement: $ => seq(
      'while', field('condition', $._expression), 'loop',
      repeat(seq($._statement, ';')),
      'end', 'while',
      description($),
    ),

    when_equation: $ => seq(
      'when', field('condition', $._expression), 'then',
      repeat(seq($._equation, ';')),
      repeat(field('elsewhen', $.elsewhen_equation_clause)),
      'end', 'when',
      description($),
    ),

    elsewhen_equation_clause: $ => prec.left(seq(
      'elsewhen', field('condition', $._expression), 'then',
      repeat(seq($._equation, ';')),
    )),

    when_statement: $ => seq(
      'when', field('condition', $._expression), 'then',
      repeat(seq($._statement, ';')),
      repeat(field('elsewhen', $.elsewhen_statement_clause)),
      'end', 'when',
      description($),
    ),

    elsewhen_statement_clause: $ => seq(
      'elsewhen', field('condition', $._expression), 'then',
      repeat(seq($._statement, ';')),
    ),

    connect_equation: $ => seq(
      'connect', '(',
      field('from', $.component_reference), ',',
      field('to', $.component_reference),
      ')',
      description($),
    ),

    // ── A.2.7 Expressions ────────────────────────────────────────────────
    _expression: $ => choice($._simple_expression, $.if_expression),

    if_expression: $ => seq(
      'if', field('condition', $._expression),
      'then', field('then', $._expression),
      repeat(field('elseif', $.elseif_expression_clause)),
      'else', field('else', $._expression),
    ),

    elseif_expression_clause: $ => seq(
      'elseif', field('condition', $._expression),
      'then', field('then', $._expression),
    ),

    _simple_expression: $ => choice($.range_expression, $._logical_expression),

    range_expression: $ => seq(
      field('start', $._logical_expression),
      ':',
      choice(
        field('stop', $._logical_expression),
        seq(
          field('step', $._logical_expression),
          ':',
          field('stop', $._logical_expression),
        ),
      ),
    ),

    _logical_expression: $ => choice($.or_expression, $._logical_term),
    or_expression: $ => seq(
      field('left', $._logical_expression),
      field('operator', 'or'),
      field('right', $._logical_term),
    ),

    _logical_term: $ => choice($.and_expression, $._logical_factor),
    and_expression: $ => seq(
      field('left', $._logical_term),
      field('operator', 'and'),
      field('right', $._logical_factor),
    ),

    _logical_factor: $ => choice($.not_expression, $._relation),
    not_expression: $ => seq(field('operator', 'not'), field('operand', $._relation)),

    _relation: $ => choice($.relational_expression, $._arithmetic_expression),
    relational_expression: $ => seq(
      field('left', $._arithmetic_expression),
      field('operator', choice('<', '<=', '>', '>=', '==', '<>')),
      field('right', $._arithmetic_expression),
    ),

    _arithmetic_expression: $ => choice(
      $.additive_expression,
      $.unary_expression,
      $._term,
    ),
    additive_expression: $ => seq(
      field('left', $._arithmetic_expression),
      field('operator', choice('+', '-', '.+', '.-')),
      field('right', $._term),
    ),
    unary_expression: $ => seq(
      field('operator', choice('+', '-', '.+', '.-')),
      field('operand', $._term),
    ),

    _term: $ => choice($.multiplicative_expression, $._factor),
    multiplicative_expression: $ => seq(
      field('left', $._term),
      field('operator', choice('*', '/', '.*', './')),
      field('right', $._factor),
    ),

    _factor: $ => choice($.power_expression, $._primary),
    power_expression: $ => seq(
      field('left', $._primary),
      field('operator', choice('^', '.^')),
      field('right', $._primary),
    ),

    _primary: $ => choice(
      $.unsigned_number,
      $.string,
      $.boolean,
      $.function_call,
      $.component_reference,
      $.parenthesized_expression,
      $.matrix_expression,
      $.array_expression,
      $.array_comprehension,
      $.end_expression,
    ),

    boolean: _ => choice('true', 'false'),
    // `end` as an expression (MLS 10.5) never starts an equation or a
    // statement: before `end`, a list of equations is closed instead.
    end_expression: _ => prec(-1, 'end'),

    function_call: $ => seq(
      field('function', choice(
        $.component_reference,
        alias('der', $.builtin_function),
        alias('initial', $.builtin_function),
        alias('pure', $.builtin_function),
      )),
      field('arguments', $.function_call_args),
    ),

    parenthesized_expression: $ => seq(
      field('list', $.output_expression_list),
      optional(choice(
        field('subscripts', $.array_subscripts),
        seq('.', field('member', $._ident)),
      )),
    ),

    matrix_expression: $ => seq(
      '[',
      sep1(field('row', $.expression_list), ';'),
      ']',
    ),

    array_expression: $ => seq('{', sep1Short(field('element', $._expression), ',', 4), '}'),

    array_comprehension: $ => seq(
      '{',
      field('element', $._expression),
      'for',
      field('indices', $.for_indices),
      '}',
    ),

    type_specifier: $ => seq(optional(field('global', '.')), field('name', $.name)),

    name: $ => sep1Short($._ident, '.', 4),

    component_reference: $ => seq(
      optional(field('global', '.')),
      sep1Short(seq($._ident, optional($.array_subscripts)), '.', 2),
    ),

    function_call_args: $ => seq(
      '(',
      optional(choice(
        seq(
          commaSep1(field('argument', $._function_argument)),
          optional(seq(',', commaSep1(field('argument', $.named_argument)))),
        ),
        commaSep1(field('argument', $.named_argument)),
        seq(
          field('argument', $._expression),
          'for',
          field('indices', $.for_indices),
        ),
      )),
      ')',
    ),

    named_argument: $ => seq(
      field('name', $._ident),
      '=',
      field('value', $._function_argument),
    ),

    _function_argument: $ => choice($.function_partial_application, $._expression),

    function_partial_application: $ => seq(
      'function',
      field('function', $.type_specifier),
      '(',
      optional(commaSep1(field('argument', $.named_argument))),
      ')',
    ),

    output_expression_list: $ => seq(
      '(',
      optional(field('element', $._expression)),
      repeat(seq(',', optional(field('element', $._expression)))),
      ')',
    ),

    expression_list: $ => commaSep1($._expression),

    array_subscripts: $ => seq('[', commaSep1($._subscript), ']'),

    _subscript: $ => choice(alias(':', $.colon), $._expression),

    description_string: $ => sep1($.string, '+'),

    annotation_clause: $ => seq('annotation', field('modification', $.class_modification)),

    // ── Lexical structure (MLS 2) ────────────────────────────────────────
    _ident: $ => choice($.identifier, $.quoted_identifier),

    identifier: _ => /[A-Za-z_][A-Za-z0-9_]*/,

    // Q-IDENT (MLS 2.3.1): any character but `'` and `\`, or an escape.
    // At least one character, and no line breaks (MLS 2.3.1 Q-CHAR).
    quoted_identifier: _ => token(seq("'", repeat1(choice(/[^'\\\r\n]/, /\\[^\r\n]/)), "'")),

    // STRING (MLS 2.4.6): may span lines. Escapes are checked when lowering
    // so that a bad escape is a precise diagnostic, not a failed token.
    string: _ => token(seq('"', repeat(choice(/[^"\\]/, /\\(.|\n)/)), '"')),

    // UNSIGNED-NUMBER (MLS 2.4.1).
    unsigned_number: _ => token(seq(
      /[0-9]+/,
      optional(seq('.', optional(/[0-9]+/))),
      optional(seq(/[eE]/, optional(/[+-]/), /[0-9]+/)),
    )),

    comment: _ => token(choice(
      seq('//', /[^\n]*/),
      seq('/*', /[^*]*\*+([^/*][^*]*\*+)*/, '/'),
    )),
  },
});
