//! Typed access to the tree-sitter tree: node kinds and field names as
//! enums (looked up once per language, then compared as integers), and a
//! child iterator that yields each child with its field.
//!
//! Generated from `grammars/tree-sitter-modelica/src/node-types.json`; when
//! the grammar gains a node kind or field, add it here (a test checks that
//! every kind and field of the grammar is known).

use smallvec::SmallVec;
use std::sync::OnceLock;
use tree_sitter::{Node, TreeCursor};

/// Named node kinds of the Modelica grammar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum K {
    AdditiveExpression,
    AlgorithmSection,
    AndExpression,
    AnnotationClause,
    ArrayComprehension,
    ArrayExpression,
    ArraySubscripts,
    AssignmentStatement,
    Boolean,
    Break,
    BreakStatement,
    BuiltinFunction,
    CallEquation,
    CallStatement,
    ClassDefinition,
    ClassElement,
    ClassModification,
    ClassOrInheritanceModification,
    ClassPrefixes,
    Colon,
    Comment,
    ComponentClause,
    ComponentClause1,
    ComponentDeclaration,
    ComponentDeclaration1,
    ComponentElement,
    ComponentReference,
    ConditionAttribute,
    ConnectEquation,
    ConstrainingClause,
    Declaration,
    DerClassSpecifier,
    DescriptionString,
    ElementModification,
    ElementRedeclaration,
    ElementReplaceable,
    ElseEquationClause,
    ElseStatementClause,
    ElseifEquationClause,
    ElseifExpressionClause,
    ElseifStatementClause,
    ElsewhenEquationClause,
    ElsewhenStatementClause,
    EndExpression,
    EnumerationClassSpecifier,
    EnumerationLiteral,
    EquationSection,
    ExpressionList,
    ExtendsClassSpecifier,
    ExtendsClause,
    ExternalClause,
    ExternalFunctionCall,
    ForEquation,
    ForIndex,
    ForIndices,
    ForStatement,
    FunctionCall,
    FunctionCallArgs,
    FunctionPartialApplication,
    Identifier,
    IfEquation,
    IfExpression,
    IfStatement,
    ImportClause,
    ImportList,
    InheritanceModification,
    LanguageSpecification,
    LongClassSpecifier,
    MatrixExpression,
    Modification,
    MultiAssignmentStatement,
    MultiplicativeExpression,
    Name,
    NamedArgument,
    NotExpression,
    OrExpression,
    OutputExpressionList,
    ParenthesizedExpression,
    PowerExpression,
    ProtectedSection,
    PublicSection,
    QuotedIdentifier,
    RangeExpression,
    RelationalExpression,
    ReturnStatement,
    ShortClassDefinition,
    ShortClassSpecifier,
    SimpleEquation,
    StoredDefinition,
    String,
    TypePrefix,
    TypeSpecifier,
    UnaryExpression,
    UnsignedNumber,
    WhenEquation,
    WhenStatement,
    WhileStatement,
    WithinClause,
    /// Anonymous tokens, ERROR, and anything unknown.
    Other,
}

/// Field names of the Modelica grammar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum F {
    Alias,
    Annotation,
    Argument,
    Arguments,
    BasePrefix,
    Call,
    Class,
    ClassModification,
    Clause,
    Component,
    Condition,
    Connect,
    Constraint,
    Declaration,
    Definition,
    Description,
    Each,
    Element,
    Else,
    Elseif,
    Elsewhen,
    Encapsulated,
    EndName,
    External,
    Final,
    From,
    Function,
    Global,
    Imports,
    Indices,
    Initial,
    Inner,
    Language,
    Left,
    List,
    Literal,
    Member,
    Modification,
    Name,
    Operand,
    Operator,
    Outer,
    Output,
    Part,
    Prefix,
    Prefixes,
    Range,
    Redeclare,
    Replaceable,
    Right,
    Row,
    Specifier,
    Start,
    Step,
    Stop,
    Subscripts,
    Target,
    Targets,
    Then,
    To,
    Type,
    Unspecified,
    Value,
    Variable,
    Wildcard,
    Within,
}

/// Anonymous tokens the lowering tells apart (keywords and operators),
/// so it compares integers instead of node kind strings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum T {
    Partial,
    Pure,
    Impure,
    Operator,
    Expandable,
    Class,
    Model,
    Record,
    Block,
    Connector,
    Type,
    Package,
    Function,
    Input,
    Output,
    Flow,
    Stream,
    Discrete,
    Parameter,
    Constant,
    Assign,
    Comma,
    Not,
    Or,
    And,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    Plus,
    Minus,
    ElemPlus,
    ElemMinus,
    Star,
    Slash,
    ElemStar,
    ElemSlash,
    Caret,
    ElemCaret,
    /// Named nodes and every other token.
    Other,
}

const TOKENS: &[(&str, T)] = &[
    ("partial", T::Partial),
    ("pure", T::Pure),
    ("impure", T::Impure),
    ("operator", T::Operator),
    ("expandable", T::Expandable),
    ("class", T::Class),
    ("model", T::Model),
    ("record", T::Record),
    ("block", T::Block),
    ("connector", T::Connector),
    ("type", T::Type),
    ("package", T::Package),
    ("function", T::Function),
    ("input", T::Input),
    ("output", T::Output),
    ("flow", T::Flow),
    ("stream", T::Stream),
    ("discrete", T::Discrete),
    ("parameter", T::Parameter),
    ("constant", T::Constant),
    (":=", T::Assign),
    (",", T::Comma),
    ("not", T::Not),
    ("or", T::Or),
    ("and", T::And),
    ("<", T::Lt),
    ("<=", T::Le),
    (">", T::Gt),
    (">=", T::Ge),
    ("==", T::Eq),
    ("<>", T::Ne),
    ("+", T::Plus),
    ("-", T::Minus),
    (".+", T::ElemPlus),
    (".-", T::ElemMinus),
    ("*", T::Star),
    ("/", T::Slash),
    (".*", T::ElemStar),
    ("./", T::ElemSlash),
    ("^", T::Caret),
    (".^", T::ElemCaret),
];

const KINDS: &[(&str, K)] = &[
    ("additive_expression", K::AdditiveExpression),
    ("algorithm_section", K::AlgorithmSection),
    ("and_expression", K::AndExpression),
    ("annotation_clause", K::AnnotationClause),
    ("array_comprehension", K::ArrayComprehension),
    ("array_expression", K::ArrayExpression),
    ("array_subscripts", K::ArraySubscripts),
    ("assignment_statement", K::AssignmentStatement),
    ("boolean", K::Boolean),
    ("break", K::Break),
    ("break_statement", K::BreakStatement),
    ("builtin_function", K::BuiltinFunction),
    ("call_equation", K::CallEquation),
    ("call_statement", K::CallStatement),
    ("class_definition", K::ClassDefinition),
    ("class_element", K::ClassElement),
    ("class_modification", K::ClassModification),
    (
        "class_or_inheritance_modification",
        K::ClassOrInheritanceModification,
    ),
    ("class_prefixes", K::ClassPrefixes),
    ("colon", K::Colon),
    ("comment", K::Comment),
    ("component_clause", K::ComponentClause),
    ("component_clause1", K::ComponentClause1),
    ("component_declaration", K::ComponentDeclaration),
    ("component_declaration1", K::ComponentDeclaration1),
    ("component_element", K::ComponentElement),
    ("component_reference", K::ComponentReference),
    ("condition_attribute", K::ConditionAttribute),
    ("connect_equation", K::ConnectEquation),
    ("constraining_clause", K::ConstrainingClause),
    ("declaration", K::Declaration),
    ("der_class_specifier", K::DerClassSpecifier),
    ("description_string", K::DescriptionString),
    ("element_modification", K::ElementModification),
    ("element_redeclaration", K::ElementRedeclaration),
    ("element_replaceable", K::ElementReplaceable),
    ("else_equation_clause", K::ElseEquationClause),
    ("else_statement_clause", K::ElseStatementClause),
    ("elseif_equation_clause", K::ElseifEquationClause),
    ("elseif_expression_clause", K::ElseifExpressionClause),
    ("elseif_statement_clause", K::ElseifStatementClause),
    ("elsewhen_equation_clause", K::ElsewhenEquationClause),
    ("elsewhen_statement_clause", K::ElsewhenStatementClause),
    ("end_expression", K::EndExpression),
    ("enumeration_class_specifier", K::EnumerationClassSpecifier),
    ("enumeration_literal", K::EnumerationLiteral),
    ("equation_section", K::EquationSection),
    ("expression_list", K::ExpressionList),
    ("extends_class_specifier", K::ExtendsClassSpecifier),
    ("extends_clause", K::ExtendsClause),
    ("external_clause", K::ExternalClause),
    ("external_function_call", K::ExternalFunctionCall),
    ("for_equation", K::ForEquation),
    ("for_index", K::ForIndex),
    ("for_indices", K::ForIndices),
    ("for_statement", K::ForStatement),
    ("function_call", K::FunctionCall),
    ("function_call_args", K::FunctionCallArgs),
    (
        "function_partial_application",
        K::FunctionPartialApplication,
    ),
    ("identifier", K::Identifier),
    ("if_equation", K::IfEquation),
    ("if_expression", K::IfExpression),
    ("if_statement", K::IfStatement),
    ("import_clause", K::ImportClause),
    ("import_list", K::ImportList),
    ("inheritance_modification", K::InheritanceModification),
    ("language_specification", K::LanguageSpecification),
    ("long_class_specifier", K::LongClassSpecifier),
    ("matrix_expression", K::MatrixExpression),
    ("modification", K::Modification),
    ("multi_assignment_statement", K::MultiAssignmentStatement),
    ("multiplicative_expression", K::MultiplicativeExpression),
    ("name", K::Name),
    ("named_argument", K::NamedArgument),
    ("not_expression", K::NotExpression),
    ("or_expression", K::OrExpression),
    ("output_expression_list", K::OutputExpressionList),
    ("parenthesized_expression", K::ParenthesizedExpression),
    ("power_expression", K::PowerExpression),
    ("protected_section", K::ProtectedSection),
    ("public_section", K::PublicSection),
    ("quoted_identifier", K::QuotedIdentifier),
    ("range_expression", K::RangeExpression),
    ("relational_expression", K::RelationalExpression),
    ("return_statement", K::ReturnStatement),
    ("short_class_definition", K::ShortClassDefinition),
    ("short_class_specifier", K::ShortClassSpecifier),
    ("simple_equation", K::SimpleEquation),
    ("stored_definition", K::StoredDefinition),
    ("string", K::String),
    ("type_prefix", K::TypePrefix),
    ("type_specifier", K::TypeSpecifier),
    ("unary_expression", K::UnaryExpression),
    ("unsigned_number", K::UnsignedNumber),
    ("when_equation", K::WhenEquation),
    ("when_statement", K::WhenStatement),
    ("while_statement", K::WhileStatement),
    ("within_clause", K::WithinClause),
];

const FIELDS: &[(&str, F)] = &[
    ("alias", F::Alias),
    ("annotation", F::Annotation),
    ("argument", F::Argument),
    ("arguments", F::Arguments),
    ("base_prefix", F::BasePrefix),
    ("call", F::Call),
    ("class", F::Class),
    ("class_modification", F::ClassModification),
    ("clause", F::Clause),
    ("component", F::Component),
    ("condition", F::Condition),
    ("connect", F::Connect),
    ("constraint", F::Constraint),
    ("declaration", F::Declaration),
    ("definition", F::Definition),
    ("description", F::Description),
    ("each", F::Each),
    ("element", F::Element),
    ("else", F::Else),
    ("elseif", F::Elseif),
    ("elsewhen", F::Elsewhen),
    ("encapsulated", F::Encapsulated),
    ("end_name", F::EndName),
    ("external", F::External),
    ("final", F::Final),
    ("from", F::From),
    ("function", F::Function),
    ("global", F::Global),
    ("imports", F::Imports),
    ("indices", F::Indices),
    ("initial", F::Initial),
    ("inner", F::Inner),
    ("language", F::Language),
    ("left", F::Left),
    ("list", F::List),
    ("literal", F::Literal),
    ("member", F::Member),
    ("modification", F::Modification),
    ("name", F::Name),
    ("operand", F::Operand),
    ("operator", F::Operator),
    ("outer", F::Outer),
    ("output", F::Output),
    ("part", F::Part),
    ("prefix", F::Prefix),
    ("prefixes", F::Prefixes),
    ("range", F::Range),
    ("redeclare", F::Redeclare),
    ("replaceable", F::Replaceable),
    ("right", F::Right),
    ("row", F::Row),
    ("specifier", F::Specifier),
    ("start", F::Start),
    ("step", F::Step),
    ("stop", F::Stop),
    ("subscripts", F::Subscripts),
    ("target", F::Target),
    ("targets", F::Targets),
    ("then", F::Then),
    ("to", F::To),
    ("type", F::Type),
    ("unspecified", F::Unspecified),
    ("value", F::Value),
    ("variable", F::Variable),
    ("wildcard", F::Wildcard),
    ("within", F::Within),
];

struct Tables {
    kinds: Vec<K>,
    tokens: Vec<T>,
    fields: Vec<Option<F>>,
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let language = causa_syntax::language();
        let count = language.node_kind_count() as u16;
        let kinds = (0..count)
            .map(|id| {
                if !language.node_kind_is_named(id) {
                    return K::Other;
                }
                let name = language.node_kind_for_id(id).unwrap_or("");
                KINDS
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map_or(K::Other, |(_, k)| *k)
            })
            .collect();
        let tokens = (0..count)
            .map(|id| {
                if language.node_kind_is_named(id) {
                    return T::Other;
                }
                let name = language.node_kind_for_id(id).unwrap_or("");
                TOKENS
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map_or(T::Other, |(_, t)| *t)
            })
            .collect();
        let fields = (0..=language.field_count() as u16)
            .map(|id| {
                let name = language.field_name_for_id(id)?;
                FIELDS.iter().find(|(n, _)| *n == name).map(|(_, f)| *f)
            })
            .collect();
        Tables {
            kinds,
            tokens,
            fields,
        }
    })
}

impl K {
    /// The kind of `n`; ERROR nodes (whose symbol is past the grammar's
    /// symbols) are `Other`.
    pub(crate) fn of(n: Node) -> K {
        K::of_id(n.kind_id())
    }

    fn of_id(id: u16) -> K {
        tables().kinds.get(id as usize).copied().unwrap_or(K::Other)
    }

    pub(crate) fn is_ident(self) -> bool {
        matches!(self, K::Identifier | K::QuotedIdentifier)
    }

    pub(crate) fn is_element(self) -> bool {
        matches!(
            self,
            K::ImportClause | K::ExtendsClause | K::ClassElement | K::ComponentElement
        )
    }

    pub(crate) fn is_equation(self) -> bool {
        matches!(
            self,
            K::SimpleEquation
                | K::IfEquation
                | K::ForEquation
                | K::ConnectEquation
                | K::WhenEquation
                | K::CallEquation
        )
    }

    pub(crate) fn is_statement(self) -> bool {
        matches!(
            self,
            K::AssignmentStatement
                | K::CallStatement
                | K::MultiAssignmentStatement
                | K::BreakStatement
                | K::ReturnStatement
                | K::IfStatement
                | K::ForStatement
                | K::WhileStatement
                | K::WhenStatement
        )
    }
}

impl T {
    /// The token with symbol `id`, `Other` for named nodes and unknown
    /// tokens.
    fn of_id(id: u16) -> T {
        tables()
            .tokens
            .get(id as usize)
            .copied()
            .unwrap_or(T::Other)
    }
}

fn field_of(id: Option<std::num::NonZeroU16>) -> Option<F> {
    let id = id?.get() as usize;
    tables().fields.get(id).copied().flatten()
}

/// One child of a node, with what the lowering asks of it read once (each
/// of these is a call into the tree-sitter C library).
#[derive(Clone, Copy)]
pub(crate) struct Child<'t> {
    pub(crate) node: Node<'t>,
    pub(crate) field: Option<F>,
    pub(crate) kind: K,
    pub(crate) tok: T,
    /// Neither an ERROR nor a MISSING node.
    pub(crate) usable: bool,
}

/// The children of one node with their fields, collected once so that
/// field lookups and repeated iteration are cheap. Most nodes have few
/// children, which stay inline (no allocation). Extras (comments) are left
/// out.
pub(crate) struct Children<'t> {
    items: SmallVec<[Child<'t>; 8]>,
}

impl<'t> Children<'t> {
    /// Collect the children of `n`, reusing `cursor`'s allocation.
    pub(crate) fn collect(cursor: &mut TreeCursor<'t>, n: Node<'t>) -> Children<'t> {
        let mut items = SmallVec::new();
        cursor.reset(n);
        if cursor.goto_first_child() {
            loop {
                let node = cursor.node();
                if !node.is_extra() {
                    let id = node.kind_id();
                    let kind = K::of_id(id);
                    items.push(Child {
                        node,
                        field: field_of(cursor.field_id()),
                        kind,
                        tok: T::of_id(id),
                        // ERROR nodes have a symbol past the grammar's.
                        usable: (id as usize) < tables().kinds.len() && !node.is_missing(),
                    });
                }
                if !cursor.goto_next_sibling() {
                    break;
                }
            }
        }
        Children { items }
    }

    /// Collect the children of `n` with a fresh cursor.
    pub(crate) fn new(n: Node<'t>) -> Children<'t> {
        Children::collect(&mut n.walk(), n)
    }

    /// The first child in `field`, unless it is an ERROR or MISSING node.
    pub(crate) fn field(&self, f: F) -> Option<Node<'t>> {
        self.field_child(f).map(|c| c.node)
    }

    /// Like [`Children::field`], with the child's kind and token.
    pub(crate) fn field_child(&self, f: F) -> Option<Child<'t>> {
        self.items
            .iter()
            .find(|c| c.field == Some(f))
            .filter(|c| c.usable)
            .copied()
    }

    /// Every usable child in `field`, in order.
    pub(crate) fn fields(&self, f: F) -> impl Iterator<Item = Node<'t>> + '_ {
        self.items
            .iter()
            .filter(move |c| c.field == Some(f) && c.usable)
            .map(|c| c.node)
    }

    pub(crate) fn first_of(&self, k: K) -> Option<Node<'t>> {
        self.items.iter().find(|c| c.kind == k).map(|c| c.node)
    }

    pub(crate) fn iter(&self) -> impl Iterator<Item = Child<'t>> + '_ {
        self.items.iter().copied()
    }
}

impl<'t> IntoIterator for Children<'t> {
    type Item = Child<'t>;
    type IntoIter = smallvec::IntoIter<[Child<'t>; 8]>;
    fn into_iter(self) -> Self::IntoIter {
        self.items.into_iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_grammar_kind_and_field_is_known() {
        let language = causa_syntax::language();
        for id in 0..language.node_kind_count() as u16 {
            if !language.node_kind_is_named(id) || !language.node_kind_is_visible(id) {
                continue;
            }
            let name = language.node_kind_for_id(id).unwrap_or("");
            if name == "ERROR" || name.starts_with('_') {
                continue;
            }
            assert!(
                KINDS.iter().any(|(n, _)| *n == name),
                "node kind `{name}` is missing from cst::K"
            );
        }
        for id in 1..=language.field_count() as u16 {
            let name = language.field_name_for_id(id).unwrap_or("");
            assert!(
                FIELDS.iter().any(|(n, _)| *n == name),
                "field `{name}` is missing from cst::F"
            );
        }
    }
}
