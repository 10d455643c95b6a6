//! The abstract syntax tree of one Modelica file (MLS 3.6 Appendix A).
//!
//! Input: produced by `causa_lower::lower` from the tree-sitter syntax tree,
//! or, identically, by the direct parser of `causa_lower::parse_and_lower`.
//! Output: read by the front end (lookup, instantiation), the editor and the
//! pretty-printer in [`crate::print`].
//!
//! Invariants:
//! - Every node derived from source carries the [`Span`] of the text it came
//!   from, in a field named `span` (tests compare trees "modulo spans" by
//!   dropping exactly those fields).
//! - The tree is a faithful image of the source: parentheses, `public`
//!   keywords and `import` spellings that carry no meaning are not kept, but
//!   everything needed to print an equivalent file is.
//! - Lowering an erroneous file gives a partial tree: constructs the parser
//!   could not read are absent, never replaced by invented values.

use causa_base::Span;
use serde::Serialize;

/// An identifier (IDENT or Q-IDENT, MLS 2.3). Quoted identifiers keep their
/// quotes: `'a b'` and `ab` are different names.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A dotted name such as `Modelica.SIunits.Voltage` (MLS A.2.7 `name`,
/// `type-specifier` when `global` says a leading dot was written).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Name {
    pub global: bool,
    pub parts: Vec<Ident>,
    pub span: Span,
}

/// A whole `.mo` file (MLS A.2.1 `stored-definition`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StoredDefinition {
    pub within: Option<Within>,
    pub classes: Vec<StoredClass>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Within {
    /// `None` for a bare `within;` (the top level).
    pub name: Option<Name>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StoredClass {
    pub is_final: bool,
    pub class: ClassDef,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ClassKind {
    Class,
    Model,
    Record,
    OperatorRecord,
    Block,
    Connector,
    ExpandableConnector,
    Type,
    Package,
    Function,
    OperatorFunction,
    Operator,
}

impl ClassKind {
    pub fn keyword(self) -> &'static str {
        match self {
            ClassKind::Class => "class",
            ClassKind::Model => "model",
            ClassKind::Record => "record",
            ClassKind::OperatorRecord => "operator record",
            ClassKind::Block => "block",
            ClassKind::Connector => "connector",
            ClassKind::ExpandableConnector => "expandable connector",
            ClassKind::Type => "type",
            ClassKind::Package => "package",
            ClassKind::Function => "function",
            ClassKind::OperatorFunction => "operator function",
            ClassKind::Operator => "operator",
        }
    }
}

/// `pure` / `impure` on a function (MLS 12.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Purity {
    Pure,
    Impure,
}

/// A class definition (MLS A.2.2 `class-definition`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassDef {
    pub encapsulated: bool,
    pub partial: bool,
    pub purity: Option<Purity>,
    pub kind: ClassKind,
    pub name: Ident,
    pub body: ClassBody,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum ClassBody {
    /// `model A "doc" ... end A;` — also `model extends A(mods) ... end A;`
    /// when `extends` is set (MLS 7.3.1).
    Long(Box<LongClass>),
    /// `type T = input Real[3](unit = "m") "doc";` (MLS 4.5.1).
    Short(Box<ShortClass>),
    /// `type E = enumeration(a "doc", b);` or `enumeration(:)` (MLS 4.9.5).
    Enumeration(Box<EnumerationClass>),
    /// `type D = der(F, x, y);` (MLS 12.7.2).
    Der(Box<DerClass>),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LongClass {
    /// The modification of `model extends A(...)`; `Some` (maybe empty)
    /// exactly when the class is a class extension.
    pub extends: Option<ExtendsSpecifier>,
    pub description: Vec<StringLit>,
    pub composition: Composition,
    /// The name after `end`, kept to report a mismatch and for the editor.
    pub end_name: Ident,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExtendsSpecifier {
    pub modification: Option<ClassModification>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShortClass {
    pub base_prefix: Option<Causality>,
    pub base: Name,
    pub subscripts: Option<Vec<Subscript>>,
    pub modification: Option<ClassModification>,
    pub description: Description,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EnumerationClass {
    /// `None` for `enumeration(:)`.
    pub literals: Option<Vec<EnumLiteral>>,
    pub description: Description,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EnumLiteral {
    pub name: Ident,
    pub description: Description,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DerClass {
    pub function: Name,
    pub variables: Vec<Ident>,
    pub description: Description,
}

/// MLS A.2.2 `composition`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Composition {
    /// Elements before the first section keyword (public).
    pub elements: Vec<Element>,
    pub sections: Vec<Section>,
    pub external: Option<External>,
    pub annotation: Option<Annotation>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Section {
    Public {
        elements: Vec<Element>,
        span: Span,
    },
    Protected {
        elements: Vec<Element>,
        span: Span,
    },
    Equation {
        initial: bool,
        equations: Vec<Equation>,
        span: Span,
    },
    Algorithm {
        initial: bool,
        statements: Vec<Statement>,
        span: Span,
    },
}

/// `external "C" y = f(x) annotation(...);` (MLS 12.9).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct External {
    pub language: Option<StringLit>,
    pub call: Option<ExternalCall>,
    pub annotation: Option<Annotation>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ExternalCall {
    pub output: Option<ComponentRef>,
    pub function: Ident,
    pub arguments: Vec<Expr>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Element {
    Import(Import),
    Extends(Extends),
    Class(ClassElement),
    Component(ComponentElement),
}

impl Element {
    pub fn span(&self) -> Span {
        match self {
            Element::Import(e) => e.span,
            Element::Extends(e) => e.span,
            Element::Class(e) => e.span,
            Element::Component(e) => e.span,
        }
    }
}

/// `redeclare final inner outer replaceable` (MLS A.2.2 `element`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ElementPrefixes {
    pub redeclare: bool,
    pub is_final: bool,
    pub inner: bool,
    pub outer: bool,
    pub replaceable: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Import {
    pub kind: ImportKind,
    pub description: Description,
    pub span: Span,
}

/// The four import forms of MLS 13.2.1.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum ImportKind {
    /// `import A.B.C;`
    Qualified(Name),
    /// `import D = A.B.C;`
    Renaming { alias: Ident, name: Name },
    /// `import A.B.*;`
    Unqualified(Name),
    /// `import A.B.{C, D};`
    Multiple { name: Name, imports: Vec<Ident> },
}

/// `extends A(mods) annotation(...)` (MLS 7.1).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Extends {
    pub base: Name,
    pub modification: Option<ClassModification>,
    pub annotation: Option<Annotation>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassElement {
    pub prefixes: ElementPrefixes,
    pub class: Box<ClassDef>,
    pub constraint: Option<Constraint>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComponentElement {
    pub prefixes: ElementPrefixes,
    pub clause: ComponentClause,
    pub constraint: Option<Constraint>,
    pub span: Span,
}

/// `constrainedby A(mods) "doc" annotation(...)` (MLS 7.3.2).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Constraint {
    pub base: Name,
    pub modification: Option<ClassModification>,
    pub description: Description,
    pub span: Span,
}

/// `parameter Real[3] a, b(start = 1) "doc";` (MLS A.2.4).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComponentClause {
    pub prefix: TypePrefix,
    pub type_name: Name,
    pub subscripts: Option<Vec<Subscript>>,
    pub components: Vec<ComponentDecl>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct TypePrefix {
    pub connector: Option<ConnectorPrefix>,
    pub variability: Option<Variability>,
    pub causality: Option<Causality>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ConnectorPrefix {
    Flow,
    Stream,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum Variability {
    Constant,
    Parameter,
    Discrete,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Causality {
    Input,
    Output,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComponentDecl {
    pub name: Ident,
    pub subscripts: Option<Vec<Subscript>>,
    pub modification: Option<Modification>,
    /// `if cond` (MLS 4.4.5).
    pub condition: Option<Expr>,
    pub description: Description,
    pub span: Span,
}

/// MLS A.2.5 `modification`: `(mods) = value`, `= value` or `:= value`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Modification {
    pub class_modification: Option<ClassModification>,
    pub value: Option<ModificationValue>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModificationValue {
    /// `:=` rather than `=` (only allowed in some contexts, MLS 7.2.6).
    pub assign: bool,
    pub value: ModificationExpr,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum ModificationExpr {
    Expr(Expr),
    /// `= break` removes a binding (MLS 7.4).
    Break {
        span: Span,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassModification {
    pub arguments: Vec<Argument>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Argument {
    Modification(ElementModification),
    /// `redeclare ...`, `replaceable ...` or both (MLS 7.3).
    Redeclaration(ElementRedeclaration),
    /// `break x` or `break connect(a, b)` in an extends modifier (MLS 7.4).
    Break(InheritanceBreak),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ElementModification {
    pub each: bool,
    pub is_final: bool,
    pub name: Name,
    pub modification: Option<Modification>,
    pub description: Vec<StringLit>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ElementRedeclaration {
    pub redeclare: bool,
    pub each: bool,
    pub is_final: bool,
    pub replaceable: bool,
    pub element: RedeclaredElement,
    pub constraint: Option<Constraint>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum RedeclaredElement {
    /// A short class definition (`package Medium = M.Water`).
    Class(Box<ClassDef>),
    /// A component clause with exactly one component.
    Component(ComponentClause),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum InheritanceBreak {
    Element(Ident),
    Connect {
        from: ComponentRef,
        to: ComponentRef,
        span: Span,
    },
}

/// A description: concatenated strings and an annotation (MLS A.2.5).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Description {
    pub strings: Vec<StringLit>,
    pub annotation: Option<Annotation>,
}

impl Description {
    pub fn is_empty(&self) -> bool {
        self.strings.is_empty() && self.annotation.is_none()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Annotation {
    pub modification: ClassModification,
    pub span: Span,
}

/// A string literal. `raw` is the source text between the quotes, escapes
/// unprocessed; [`StringLit::value`] decodes them (MLS 2.4.6).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StringLit {
    pub raw: String,
    pub span: Span,
}

impl StringLit {
    /// The string's value with escapes decoded. Unknown escapes (reported
    /// by lowering) keep the escaped character.
    pub fn value(&self) -> String {
        let mut out = String::with_capacity(self.raw.len());
        let mut chars = self.raw.chars();
        while let Some(c) = chars.next() {
            if c != '\\' {
                out.push(c);
                continue;
            }
            match chars.next() {
                Some('n') => out.push('\n'),
                Some('t') => out.push('\t'),
                Some('r') => out.push('\r'),
                Some('a') => out.push('\u{7}'),
                Some('b') => out.push('\u{8}'),
                Some('f') => out.push('\u{c}'),
                Some('v') => out.push('\u{b}'),
                Some(other) => out.push(other),
                None => out.push('\\'),
            }
        }
        out
    }
}

// ── Equations and statements (MLS A.2.6) ─────────────────────────────────

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Equation {
    pub kind: EquationKind,
    pub description: Description,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum EquationKind {
    Simple {
        lhs: Expr,
        rhs: Expr,
    },
    If {
        branches: Vec<EquationBranch>,
        else_branch: Option<Vec<Equation>>,
    },
    For {
        indices: Vec<ForIndex>,
        body: Vec<Equation>,
    },
    Connect {
        from: ComponentRef,
        to: ComponentRef,
    },
    When {
        branches: Vec<EquationBranch>,
    },
    Call {
        function: ComponentRef,
        arguments: CallArguments,
    },
}

/// `if`/`elseif`/`when`/`elsewhen` condition with its body.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EquationBranch {
    pub condition: Expr,
    pub body: Vec<Equation>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statement {
    pub kind: StatementKind,
    pub description: Description,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum StatementKind {
    Assignment {
        target: ComponentRef,
        value: Expr,
    },
    Call {
        function: ComponentRef,
        arguments: CallArguments,
    },
    /// `(a, , b) := f(x);` — `None` for an omitted output.
    MultiAssignment {
        targets: Vec<Option<Expr>>,
        function: ComponentRef,
        arguments: CallArguments,
    },
    Break,
    Return,
    If {
        branches: Vec<StatementBranch>,
        else_branch: Option<Vec<Statement>>,
    },
    For {
        indices: Vec<ForIndex>,
        body: Vec<Statement>,
    },
    While {
        condition: Expr,
        body: Vec<Statement>,
    },
    When {
        branches: Vec<StatementBranch>,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StatementBranch {
    pub condition: Expr,
    pub body: Vec<Statement>,
}

/// `i in 1:n`, or `i` alone with a deduced range (MLS 10.4.1.1).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ForIndex {
    pub name: Ident,
    pub range: Option<Expr>,
    pub span: Span,
}

// ── Expressions (MLS A.2.7) ──────────────────────────────────────────────

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum ExprKind {
    /// UNSIGNED-INTEGER literal.
    Integer(u64),
    /// UNSIGNED-REAL literal (or an integer literal with `.`/exponent).
    Real(f64),
    String(StringLit),
    Bool(bool),
    Ref(ComponentRef),
    Call {
        function: CallTarget,
        arguments: CallArguments,
    },
    Unary {
        op: UnaryOp,
        operand: Box<Expr>,
    },
    Binary {
        op: BinaryOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    /// `if c1 then e1 elseif c2 then e2 else e3`.
    If {
        branches: Vec<(Expr, Expr)>,
        else_value: Box<Expr>,
    },
    /// `start : stop` or `start : step : stop`.
    Range {
        start: Box<Expr>,
        step: Option<Box<Expr>>,
        stop: Box<Expr>,
    },
    /// `{a, b, c}`.
    Array(Vec<Expr>),
    /// `{e for i in r}`.
    Comprehension {
        element: Box<Expr>,
        indices: Vec<ForIndex>,
    },
    /// `[a, b; c, d]`, rows of columns.
    Matrix(Vec<Vec<Expr>>),
    /// A parenthesized output-expression-list with several (or omitted)
    /// elements: `(a, b)`. A single parenthesized expression is not kept as
    /// a node; the tree's shape already says how it groups.
    Tuple(Vec<Option<Expr>>),
    /// `(expr)[i, j]` (MLS 3.6 A.2.7 primary).
    Subscripted {
        base: Box<Expr>,
        subscripts: Vec<Subscript>,
    },
    /// `(expr).name`.
    Member {
        base: Box<Expr>,
        member: Ident,
    },
    /// `end` inside a subscript (MLS 10.5.1).
    End,
    /// `function F(a = 1)` as a call argument (MLS 12.4.2.1).
    PartialApplication {
        function: Name,
        arguments: Vec<NamedArgument>,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum CallTarget {
    Ref(ComponentRef),
    /// `der`, `initial` or `pure`, which are keywords (MLS 2.3.3).
    Builtin(Ident),
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CallArguments {
    pub positional: Vec<Expr>,
    pub named: Vec<NamedArgument>,
    /// `f(e for i in r)`: a reduction (MLS 10.3.4); `positional` then holds
    /// exactly the one expression.
    pub iterators: Option<Vec<ForIndex>>,
    pub span: Option<Span>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NamedArgument {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum UnaryOp {
    Not,
    Minus,
    Plus,
    ElemMinus,
    ElemPlus,
}

impl UnaryOp {
    pub fn symbol(self) -> &'static str {
        match self {
            UnaryOp::Not => "not",
            UnaryOp::Minus => "-",
            UnaryOp::Plus => "+",
            UnaryOp::ElemMinus => ".-",
            UnaryOp::ElemPlus => ".+",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum BinaryOp {
    Or,
    And,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    Add,
    Sub,
    ElemAdd,
    ElemSub,
    Mul,
    Div,
    ElemMul,
    ElemDiv,
    Pow,
    ElemPow,
}

impl BinaryOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinaryOp::Or => "or",
            BinaryOp::And => "and",
            BinaryOp::Lt => "<",
            BinaryOp::Le => "<=",
            BinaryOp::Gt => ">",
            BinaryOp::Ge => ">=",
            BinaryOp::Eq => "==",
            BinaryOp::Ne => "<>",
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::ElemAdd => ".+",
            BinaryOp::ElemSub => ".-",
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
            BinaryOp::ElemMul => ".*",
            BinaryOp::ElemDiv => "./",
            BinaryOp::Pow => "^",
            BinaryOp::ElemPow => ".^",
        }
    }

    /// Binding strength following the MLS A.2.7 productions: `or` 1, `and`
    /// 2, relations 4, additive 5, multiplicative 6, power 7 (`not` is 3 and
    /// unary `+`/`-` sit at the additive level).
    pub fn precedence(self) -> u8 {
        match self {
            BinaryOp::Or => 1,
            BinaryOp::And => 2,
            BinaryOp::Lt
            | BinaryOp::Le
            | BinaryOp::Gt
            | BinaryOp::Ge
            | BinaryOp::Eq
            | BinaryOp::Ne => 4,
            BinaryOp::Add | BinaryOp::Sub | BinaryOp::ElemAdd | BinaryOp::ElemSub => 5,
            BinaryOp::Mul | BinaryOp::Div | BinaryOp::ElemMul | BinaryOp::ElemDiv => 6,
            BinaryOp::Pow | BinaryOp::ElemPow => 7,
        }
    }
}

/// A component reference `a.b[1].c` (MLS A.2.7 `component-reference`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComponentRef {
    pub global: bool,
    pub parts: Vec<RefPart>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RefPart {
    pub name: Ident,
    pub subscripts: Option<Vec<Subscript>>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Subscript {
    /// `:` — the whole dimension.
    Colon {
        span: Span,
    },
    Expr(Expr),
}

impl StoredDefinition {
    /// The dotted name of the `within` clause, if any (`""` for `within;`).
    pub fn within_name(&self) -> Option<String> {
        self.within.as_ref().map(|w| match &w.name {
            Some(n) => n.to_dotted(),
            None => String::new(),
        })
    }

    /// Names of the top-level classes, in order.
    pub fn class_names(&self) -> impl Iterator<Item = &str> {
        self.classes.iter().map(|c| c.class.name.name.as_str())
    }
}

impl Name {
    /// `A.B.C` (with a leading `.` if global).
    pub fn to_dotted(&self) -> String {
        let mut s = String::new();
        if self.global {
            s.push('.');
        }
        for (i, p) in self.parts.iter().enumerate() {
            if i > 0 {
                s.push('.');
            }
            s.push_str(&p.name);
        }
        s
    }
}
