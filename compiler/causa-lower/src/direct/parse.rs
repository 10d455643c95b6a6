//! The direct parser: recursive descent over [`super::lex`]'s tokens,
//! building the `causa_ir::ast` tree that `causa_syntax::parse` +
//! [`crate::lower`] build, node for node and span for span.
//!
//! Each function follows one production of the tree-sitter grammar
//! (`grammars/tree-sitter-modelica/grammar.js`, itself MLS 3.6 Appendix A)
//! and makes the AST node the lowering makes from that production's syntax
//! node; a node's span runs from its first token to its last, as a
//! tree-sitter node's does (comments inside included, around it not).
//! Where the grammar's LR(1) table chooses by precedence (`end` and
//! `initial` at the start of an equation close the list, `prec.left` and
//! `prec(-1)` in the grammar), this parser takes the same choice.
//!
//! It never recovers: at the first token it does not expect, or where the
//! lowering would report something (a mismatched `end` name, an integer
//! literal out of range, nesting past [`MAX_DEPTH`]), it returns [`Bail`]
//! and the caller parses the file with tree-sitter instead.
//!
//! Depth: the lowering counts one level for each class definition, class
//! modification, equation, statement and expression it enters and reports
//! EP006 past [`MAX_DEPTH`]. `depth` here counts the same levels for the
//! non-expression nodes around the current place, and every expression
//! carries its height (the most levels on a path down from it, itself
//! included), so `depth + height > MAX_DEPTH` is exactly where the lowering
//! would report EP006: this parser gives up there. `nest` (its own
//! recursion, [`NEST_LIMIT`]) and a stack budget ([`STACK_BUDGET`]) bound
//! the stack far below that; expressions go by operator precedence in one
//! frame per parenthesis, call or array level, not one per grammar level.

use super::lex::{Tok, Token};
use crate::MAX_DEPTH;
use causa_base::{FileId, Span};
use causa_ir::ast;
use smallvec::SmallVec;

/// The direct parser gave up: the caller falls back to tree-sitter.
#[derive(Debug)]
pub(crate) struct Bail;

type R<T> = Result<T, Bail>;

/// Nested levels (lowering depth plus this parser's expression recursion)
/// past which the parser gives up to keep its stack small; MSL files nest
/// a few dozen levels.
const NEST_LIMIT: u32 = 160;

/// Bytes of stack this parser may use below its entry before it gives up
/// (a guard beside `NEST_LIMIT` for unoptimised builds, whose frames are
/// many times larger; a test thread has 2 MiB).
const STACK_BUDGET: usize = 1 << 20;

/// An expression and its height in the lowering's depth count.
struct E {
    e: ast::Expr,
    h: u32,
}

pub(crate) struct Parser<'t> {
    text: &'t str,
    toks: &'t [Token],
    pos: usize,
    file: FileId,
    depth: u32,
    nest: u32,
    prev_end: u32,
    /// The address of a local of [`Parser::stored_definition`].
    stack_base: usize,
}

fn is_ident(t: Tok) -> bool {
    matches!(t, Tok::Ident | Tok::QIdent)
}

fn starts_class(t: Tok) -> bool {
    use Tok::*;
    matches!(
        t,
        Encapsulated
            | Partial
            | Class
            | Model
            | Record
            | Block
            | Expandable
            | Connector
            | Type
            | Package
            | Function
            | Operator
            | Pure
            | Impure
    )
}

fn starts_element(t: Tok) -> bool {
    use Tok::*;
    starts_class(t)
        || matches!(
            t,
            Import
                | Extends
                | Redeclare
                | Final
                | Inner
                | Outer
                | Replaceable
                | Flow
                | Stream
                | Discrete
                | Parameter
                | Constant
                | Input
                | Output
                | Dot
                | Ident
                | QIdent
        )
}

fn starts_statement(t: Tok) -> bool {
    use Tok::*;
    matches!(
        t,
        Ident | QIdent | Dot | LParen | Break | Return | If | For | While | When
    )
}

/// Tokens that end a list of equations instead of starting an equation:
/// the grammar reduces the list on `end` and `initial` (`prec.left` on the
/// sections and clauses, `prec(-1)` on `end_expression`).
fn ends_equations(t: Tok) -> bool {
    use Tok::*;
    matches!(
        t,
        End | Initial
            | Equation
            | Algorithm
            | Public
            | Protected
            | External
            | Annotation
            | Else
            | Elseif
            | Elsewhen
            | Eof
    )
}

impl<'t> Parser<'t> {
    pub(crate) fn new(file: FileId, text: &'t str, toks: &'t [Token]) -> Parser<'t> {
        Parser {
            text,
            toks,
            pos: 0,
            file,
            depth: 0,
            nest: 0,
            prev_end: 0,
            stack_base: 0,
        }
    }

    // ── Tokens ───────────────────────────────────────────────────────────

    fn tok(&self) -> Tok {
        self.toks[self.pos].kind
    }

    fn peek(&self, k: usize) -> Tok {
        self.toks.get(self.pos + k).map_or(Tok::Eof, |t| t.kind)
    }

    fn start(&self) -> u32 {
        self.toks[self.pos].start
    }

    fn bump(&mut self) -> Token {
        let t = self.toks[self.pos];
        if t.kind != Tok::Eof {
            self.pos += 1;
            self.prev_end = t.end;
        }
        t
    }

    fn eat(&mut self, k: Tok) -> bool {
        if self.tok() == k {
            self.bump();
            true
        } else {
            false
        }
    }

    fn expect(&mut self, k: Tok) -> R<Token> {
        if self.tok() == k {
            Ok(self.bump())
        } else {
            Err(Bail)
        }
    }

    /// From `start` to the end of the last token taken.
    fn sp(&self, start: u32) -> Span {
        Span {
            file: self.file,
            start,
            end: self.prev_end,
        }
    }

    fn tspan(&self, t: Token) -> Span {
        Span {
            file: self.file,
            start: t.start,
            end: t.end,
        }
    }

    fn slice(&self, t: Token) -> &'t str {
        self.text
            .get(t.start as usize..t.end as usize)
            .unwrap_or("")
    }

    fn ident(&mut self) -> R<ast::Ident> {
        if !is_ident(self.tok()) {
            return Err(Bail);
        }
        let t = self.bump();
        Ok(ast::Ident {
            name: self.slice(t).to_string(),
            span: self.tspan(t),
        })
    }

    fn string_lit(&mut self) -> R<ast::StringLit> {
        let t = self.expect(Tok::String)?;
        let raw = self
            .text
            .get(t.start as usize + 1..t.end as usize - 1)
            .unwrap_or("")
            .to_string();
        Ok(ast::StringLit {
            raw,
            span: self.tspan(t),
        })
    }

    /// Enters a class definition, class modification, equation or
    /// statement (one level of the lowering's depth).
    fn enter(&mut self) -> R<()> {
        if self.depth >= MAX_DEPTH || self.depth + self.nest >= NEST_LIMIT || self.deep_stack() {
            return Err(Bail);
        }
        self.depth += 1;
        Ok(())
    }

    /// Whether this parser has used more than [`STACK_BUDGET`] of stack.
    fn deep_stack(&self) -> bool {
        let here = 0u8;
        let at = std::ptr::from_ref(&here) as usize;
        std::hint::black_box(at).abs_diff(self.stack_base) > STACK_BUDGET
    }

    fn leave(&mut self) {
        self.depth -= 1;
    }

    // ── Stored definition and classes ────────────────────────────────────

    pub(crate) fn stored_definition(&mut self) -> R<ast::StoredDefinition> {
        let base = 0u8;
        self.stack_base = std::ptr::from_ref(&base) as usize;
        let mut within = None;
        if self.tok() == Tok::Within {
            let s = self.bump().start;
            let name = if self.tok() == Tok::Semi {
                None
            } else {
                Some(self.name()?)
            };
            self.expect(Tok::Semi)?;
            within = Some(ast::Within {
                name,
                span: self.sp(s),
            });
        }
        let mut classes = Vec::new();
        while self.tok() != Tok::Eof {
            let is_final = self.eat(Tok::Final);
            let class = self.class_definition()?;
            self.expect(Tok::Semi)?;
            classes.push(ast::StoredClass { is_final, class });
        }
        Ok(ast::StoredDefinition {
            within,
            classes,
            span: self.root_span(),
        })
    }

    /// The span of tree-sitter's root node: from the first token or
    /// comment to the end of the text.
    fn root_span(&self) -> Span {
        let bytes = self.text.as_bytes();
        let mut i = 0;
        while i < bytes.len() {
            match bytes[i] {
                b' ' | b'\t' | b'\n' | b'\r' => i += 1,
                0xEF if bytes.get(i + 1..i + 3) == Some(&[0xBB, 0xBF]) => i += 3,
                _ => break,
            }
        }
        Span {
            file: self.file,
            start: i as u32,
            end: bytes.len() as u32,
        }
    }

    fn class_definition(&mut self) -> R<ast::ClassDef> {
        self.enter()?;
        let s = self.start();
        let encapsulated = self.eat(Tok::Encapsulated);
        let (partial, purity, kind) = self.class_prefixes()?;
        let (name, body) = self.class_specifier(false)?;
        self.leave();
        Ok(ast::ClassDef {
            encapsulated,
            partial,
            purity,
            kind,
            name,
            body,
            span: self.sp(s),
        })
    }

    fn class_prefixes(&mut self) -> R<(bool, Option<ast::Purity>, ast::ClassKind)> {
        use ast::ClassKind as C;
        let partial = self.eat(Tok::Partial);
        let mut purity = None;
        let kind = match self.bump().kind {
            Tok::Class => C::Class,
            Tok::Model => C::Model,
            Tok::Record => C::Record,
            Tok::Block => C::Block,
            Tok::Connector => C::Connector,
            Tok::Type => C::Type,
            Tok::Package => C::Package,
            Tok::Function => C::Function,
            Tok::Expandable => {
                self.expect(Tok::Connector)?;
                C::ExpandableConnector
            }
            Tok::Operator => {
                if self.eat(Tok::Record) {
                    C::OperatorRecord
                } else if self.eat(Tok::Function) {
                    C::OperatorFunction
                } else {
                    C::Operator
                }
            }
            t @ (Tok::Pure | Tok::Impure) => {
                purity = Some(if t == Tok::Pure {
                    ast::Purity::Pure
                } else {
                    ast::Purity::Impure
                });
                let operator = self.eat(Tok::Operator);
                self.expect(Tok::Function)?;
                if operator {
                    C::OperatorFunction
                } else {
                    C::Function
                }
            }
            _ => return Err(Bail),
        };
        Ok((partial, purity, kind))
    }

    /// A class specifier; `short_only` for the short class definition of
    /// a redeclaration (short and enumeration specifiers only).
    fn class_specifier(&mut self, short_only: bool) -> R<(ast::Ident, ast::ClassBody)> {
        if self.tok() == Tok::Extends {
            if short_only {
                return Err(Bail);
            }
            self.bump();
            let name = self.ident()?;
            let modification = if self.tok() == Tok::LParen {
                Some(self.class_modification(false)?)
            } else {
                None
            };
            let body = self.long_class(&name, Some(ast::ExtendsSpecifier { modification }))?;
            return Ok((name, body));
        }
        let name = self.ident()?;
        if self.tok() != Tok::Equals {
            if short_only {
                return Err(Bail);
            }
            let body = self.long_class(&name, None)?;
            return Ok((name, body));
        }
        self.bump();
        let body = match self.tok() {
            Tok::Enumeration => {
                self.bump();
                self.expect(Tok::LParen)?;
                let literals = if self.eat(Tok::Colon) {
                    None
                } else {
                    let mut v = Vec::new();
                    if self.tok() != Tok::RParen {
                        loop {
                            v.push(self.enum_literal()?);
                            if !self.eat(Tok::Comma) {
                                break;
                            }
                        }
                    }
                    Some(v)
                };
                self.expect(Tok::RParen)?;
                ast::ClassBody::Enumeration(Box::new(ast::EnumerationClass {
                    literals,
                    description: self.description()?,
                }))
            }
            Tok::Der => {
                if short_only {
                    return Err(Bail);
                }
                self.bump();
                self.expect(Tok::LParen)?;
                let function = self.type_specifier()?;
                self.expect(Tok::Comma)?;
                let mut variables = vec![self.ident()?];
                while self.eat(Tok::Comma) {
                    variables.push(self.ident()?);
                }
                self.expect(Tok::RParen)?;
                ast::ClassBody::Der(Box::new(ast::DerClass {
                    function,
                    variables,
                    description: self.description()?,
                }))
            }
            _ => {
                let base_prefix = match self.tok() {
                    Tok::Input => Some(ast::Causality::Input),
                    Tok::Output => Some(ast::Causality::Output),
                    _ => None,
                };
                if base_prefix.is_some() {
                    self.bump();
                }
                let base = self.type_specifier()?;
                let subscripts = if self.tok() == Tok::LBracket {
                    Some(self.array_subscripts()?.0)
                } else {
                    None
                };
                let modification = if self.tok() == Tok::LParen {
                    Some(self.class_modification(false)?)
                } else {
                    None
                };
                ast::ClassBody::Short(Box::new(ast::ShortClass {
                    base_prefix,
                    base,
                    subscripts,
                    modification,
                    description: self.description()?,
                }))
            }
        };
        Ok((name, body))
    }

    /// The rest of a long class specifier after its name (and the
    /// modification of a class extension).
    fn long_class(
        &mut self,
        name: &ast::Ident,
        extends: Option<ast::ExtendsSpecifier>,
    ) -> R<ast::ClassBody> {
        let description = self.description_string()?;
        let composition = self.composition()?;
        self.expect(Tok::End)?;
        let end_name = self.ident()?;
        if end_name.name != name.name {
            // EP003: the lowering reports it.
            return Err(Bail);
        }
        Ok(ast::ClassBody::Long(Box::new(ast::LongClass {
            extends,
            description,
            composition,
            end_name,
        })))
    }

    fn enum_literal(&mut self) -> R<ast::EnumLiteral> {
        let s = self.start();
        let name = self.ident()?;
        let description = self.description()?;
        Ok(ast::EnumLiteral {
            name,
            description,
            span: self.sp(s),
        })
    }

    fn composition(&mut self) -> R<ast::Composition> {
        let elements = self.element_list()?;
        let mut sections = Vec::new();
        loop {
            let s = self.start();
            match self.tok() {
                Tok::Public => {
                    self.bump();
                    let elements = self.element_list()?;
                    sections.push(ast::Section::Public {
                        elements,
                        span: self.sp(s),
                    });
                }
                Tok::Protected => {
                    self.bump();
                    let elements = self.element_list()?;
                    sections.push(ast::Section::Protected {
                        elements,
                        span: self.sp(s),
                    });
                }
                Tok::Initial | Tok::Equation | Tok::Algorithm => {
                    let initial = self.eat(Tok::Initial);
                    match self.bump().kind {
                        Tok::Equation => {
                            let equations = self.equation_list()?;
                            sections.push(ast::Section::Equation {
                                initial,
                                equations,
                                span: self.sp(s),
                            });
                        }
                        Tok::Algorithm => {
                            let statements = self.statement_list()?;
                            sections.push(ast::Section::Algorithm {
                                initial,
                                statements,
                                span: self.sp(s),
                            });
                        }
                        _ => return Err(Bail),
                    }
                }
                _ => break,
            }
        }
        let external = if self.tok() == Tok::External {
            Some(self.external()?)
        } else {
            None
        };
        let annotation = if self.tok() == Tok::Annotation {
            let a = self.annotation()?;
            self.expect(Tok::Semi)?;
            Some(a)
        } else {
            None
        };
        Ok(ast::Composition {
            elements,
            sections,
            external,
            annotation,
        })
    }

    fn element_list(&mut self) -> R<Vec<ast::Element>> {
        let mut out = Vec::new();
        while starts_element(self.tok()) {
            out.push(self.element()?);
            self.expect(Tok::Semi)?;
        }
        Ok(out)
    }

    fn external(&mut self) -> R<ast::External> {
        let s = self.bump().start;
        let language = if self.tok() == Tok::String {
            Some(self.string_lit()?)
        } else {
            None
        };
        let call = if matches!(self.tok(), Tok::Ident | Tok::QIdent | Tok::Dot) {
            let cs = self.start();
            let output = if is_ident(self.tok()) && self.peek(1) == Tok::LParen {
                None
            } else {
                let (cr, _) = self.component_reference()?;
                self.expect(Tok::Equals)?;
                Some(cr)
            };
            let function = self.ident()?;
            self.expect(Tok::LParen)?;
            let arguments = if self.tok() == Tok::RParen {
                Vec::new()
            } else {
                self.expression_list()?.0
            };
            self.expect(Tok::RParen)?;
            Some(ast::ExternalCall {
                output,
                function,
                arguments,
                span: self.sp(cs),
            })
        } else {
            None
        };
        let annotation = if self.tok() == Tok::Annotation {
            Some(self.annotation()?)
        } else {
            None
        };
        self.expect(Tok::Semi)?;
        Ok(ast::External {
            language,
            call,
            annotation,
            span: self.sp(s),
        })
    }

    // ── Elements ─────────────────────────────────────────────────────────

    fn element(&mut self) -> R<ast::Element> {
        let s = self.start();
        match self.tok() {
            Tok::Import => return Ok(ast::Element::Import(self.import()?)),
            Tok::Extends => return Ok(ast::Element::Extends(self.extends_clause()?)),
            _ => {}
        }
        let mut prefixes = ast::ElementPrefixes::default();
        loop {
            match self.tok() {
                Tok::Redeclare => prefixes.redeclare = true,
                Tok::Final => prefixes.is_final = true,
                Tok::Inner => prefixes.inner = true,
                Tok::Outer => prefixes.outer = true,
                _ => break,
            }
            self.bump();
        }
        prefixes.replaceable = self.eat(Tok::Replaceable);
        if starts_class(self.tok()) {
            let class = self.class_definition()?;
            let constraint = self.element_constraint(prefixes.replaceable)?;
            Ok(ast::Element::Class(ast::ClassElement {
                prefixes,
                class: Box::new(class),
                constraint,
                span: self.sp(s),
            }))
        } else {
            let clause = self.component_clause()?;
            let constraint = self.element_constraint(prefixes.replaceable)?;
            Ok(ast::Element::Component(ast::ComponentElement {
                prefixes,
                clause,
                constraint,
                span: self.sp(s),
            }))
        }
    }

    /// The constraining clause of a replaceable element, with the
    /// description after it.
    fn element_constraint(&mut self, replaceable: bool) -> R<Option<ast::Constraint>> {
        if !replaceable || self.tok() != Tok::Constrainedby {
            return Ok(None);
        }
        let mut c = self.constraining_clause()?;
        c.description = self.description()?;
        Ok(Some(c))
    }

    fn constraining_clause(&mut self) -> R<ast::Constraint> {
        let s = self.expect(Tok::Constrainedby)?.start;
        let base = self.type_specifier()?;
        let modification = if self.tok() == Tok::LParen {
            Some(self.class_modification(false)?)
        } else {
            None
        };
        Ok(ast::Constraint {
            base,
            modification,
            description: ast::Description::default(),
            span: self.sp(s),
        })
    }

    fn import(&mut self) -> R<ast::Import> {
        let s = self.bump().start;
        let kind = if is_ident(self.tok()) && self.peek(1) == Tok::Equals {
            let alias = self.ident()?;
            self.bump();
            let name = self.name()?;
            ast::ImportKind::Renaming { alias, name }
        } else {
            let ps = self.start();
            let mut parts = vec![self.ident()?];
            let mut wildcard = false;
            let mut list = None;
            loop {
                match (self.tok(), self.peek(1)) {
                    (Tok::Dot, Tok::Ident | Tok::QIdent) => {
                        self.bump();
                        parts.push(self.ident()?);
                    }
                    (Tok::Dot, Tok::Star) => {
                        self.bump();
                        self.bump();
                        wildcard = true;
                        break;
                    }
                    (Tok::DotStar, _) => {
                        self.bump();
                        wildcard = true;
                        break;
                    }
                    (Tok::Dot, Tok::LBrace) => {
                        self.bump();
                        self.bump();
                        let mut imports = vec![self.ident()?];
                        while self.eat(Tok::Comma) {
                            imports.push(self.ident()?);
                        }
                        self.expect(Tok::RBrace)?;
                        list = Some(imports);
                        break;
                    }
                    (Tok::Dot, _) => return Err(Bail),
                    _ => break,
                }
            }
            let end = parts.last().map_or(ps, |p| p.span.end);
            let name = ast::Name {
                global: false,
                parts,
                span: Span {
                    file: self.file,
                    start: ps,
                    end,
                },
            };
            if wildcard {
                ast::ImportKind::Unqualified(name)
            } else if let Some(imports) = list {
                ast::ImportKind::Multiple { name, imports }
            } else {
                ast::ImportKind::Qualified(name)
            }
        };
        let description = self.description()?;
        Ok(ast::Import {
            kind,
            description,
            span: self.sp(s),
        })
    }

    fn extends_clause(&mut self) -> R<ast::Extends> {
        let s = self.bump().start;
        let base = self.type_specifier()?;
        let modification = if self.tok() == Tok::LParen {
            Some(self.class_modification(true)?)
        } else {
            None
        };
        let annotation = if self.tok() == Tok::Annotation {
            Some(self.annotation()?)
        } else {
            None
        };
        Ok(ast::Extends {
            base,
            modification,
            annotation,
            span: self.sp(s),
        })
    }

    fn type_prefix(&mut self) -> ast::TypePrefix {
        let mut p = ast::TypePrefix::default();
        match self.tok() {
            Tok::Flow => p.connector = Some(ast::ConnectorPrefix::Flow),
            Tok::Stream => p.connector = Some(ast::ConnectorPrefix::Stream),
            _ => {}
        }
        if p.connector.is_some() {
            self.bump();
        }
        match self.tok() {
            Tok::Discrete => p.variability = Some(ast::Variability::Discrete),
            Tok::Parameter => p.variability = Some(ast::Variability::Parameter),
            Tok::Constant => p.variability = Some(ast::Variability::Constant),
            _ => {}
        }
        if p.variability.is_some() {
            self.bump();
        }
        match self.tok() {
            Tok::Input => p.causality = Some(ast::Causality::Input),
            Tok::Output => p.causality = Some(ast::Causality::Output),
            _ => {}
        }
        if p.causality.is_some() {
            self.bump();
        }
        p
    }

    fn component_clause(&mut self) -> R<ast::ComponentClause> {
        let s = self.start();
        let prefix = self.type_prefix();
        let type_name = self.type_specifier()?;
        let subscripts = if self.tok() == Tok::LBracket {
            Some(self.array_subscripts()?.0)
        } else {
            None
        };
        let mut components = vec![self.component_declaration()?];
        while self.eat(Tok::Comma) {
            components.push(self.component_declaration()?);
        }
        Ok(ast::ComponentClause {
            prefix,
            type_name,
            subscripts,
            components,
            span: self.sp(s),
        })
    }

    fn component_declaration(&mut self) -> R<ast::ComponentDecl> {
        let s = self.start();
        let name = self.ident()?;
        let subscripts = if self.tok() == Tok::LBracket {
            Some(self.array_subscripts()?.0)
        } else {
            None
        };
        let modification = self.opt_modification()?;
        let condition = if self.eat(Tok::If) {
            Some(self.expression()?.e)
        } else {
            None
        };
        let description = self.description()?;
        Ok(ast::ComponentDecl {
            name,
            subscripts,
            modification,
            condition,
            description,
            span: self.sp(s),
        })
    }

    // ── Modifications ────────────────────────────────────────────────────

    fn opt_modification(&mut self) -> R<Option<ast::Modification>> {
        if matches!(self.tok(), Tok::LParen | Tok::Equals | Tok::Assign) {
            Ok(Some(self.modification()?))
        } else {
            Ok(None)
        }
    }

    fn modification(&mut self) -> R<ast::Modification> {
        let s = self.start();
        let (class_modification, value) = match self.tok() {
            Tok::LParen => {
                let cm = self.class_modification(false)?;
                let value = if self.eat(Tok::Equals) {
                    Some(ast::ModificationValue {
                        assign: false,
                        value: self.modification_expression()?,
                    })
                } else {
                    None
                };
                (Some(cm), value)
            }
            t @ (Tok::Equals | Tok::Assign) => {
                self.bump();
                let value = ast::ModificationValue {
                    assign: t == Tok::Assign,
                    value: self.modification_expression()?,
                };
                (None, Some(value))
            }
            _ => return Err(Bail),
        };
        Ok(ast::Modification {
            class_modification,
            value,
            span: self.sp(s),
        })
    }

    fn modification_expression(&mut self) -> R<ast::ModificationExpr> {
        if self.tok() == Tok::Break {
            let t = self.bump();
            return Ok(ast::ModificationExpr::Break {
                span: self.tspan(t),
            });
        }
        Ok(ast::ModificationExpr::Expr(self.expression()?.e))
    }

    /// A class modification; `inheritance` for an extends clause's, which
    /// may also hold `break` (MLS 7.4).
    fn class_modification(&mut self, inheritance: bool) -> R<ast::ClassModification> {
        self.enter()?;
        let s = self.expect(Tok::LParen)?.start;
        let mut arguments = Vec::new();
        if self.tok() != Tok::RParen {
            loop {
                arguments.push(self.argument(inheritance)?);
                if !self.eat(Tok::Comma) {
                    break;
                }
            }
        }
        self.expect(Tok::RParen)?;
        self.leave();
        Ok(ast::ClassModification {
            arguments,
            span: self.sp(s),
        })
    }

    fn argument(&mut self, inheritance: bool) -> R<ast::Argument> {
        let s = self.start();
        if self.eat(Tok::Redeclare) {
            let each = self.eat(Tok::Each);
            let is_final = self.eat(Tok::Final);
            let replaceable = self.eat(Tok::Replaceable);
            let element = self.redeclared_element()?;
            let constraint = if replaceable && self.tok() == Tok::Constrainedby {
                Some(self.constraining_clause()?)
            } else {
                None
            };
            return Ok(ast::Argument::Redeclaration(ast::ElementRedeclaration {
                redeclare: true,
                each,
                is_final,
                replaceable,
                element,
                constraint,
                span: self.sp(s),
            }));
        }
        if inheritance && self.eat(Tok::Break) {
            if self.tok() == Tok::Connect {
                let cs = self.start();
                let (from, to) = self.connect_clause()?;
                // The connect equation's description is not lowered.
                self.description()?;
                return Ok(ast::Argument::Break(ast::InheritanceBreak::Connect {
                    from,
                    to,
                    span: self.sp(cs),
                }));
            }
            return Ok(ast::Argument::Break(ast::InheritanceBreak::Element(
                self.ident()?,
            )));
        }
        let each = self.eat(Tok::Each);
        let is_final = self.eat(Tok::Final);
        if self.eat(Tok::Replaceable) {
            let element = self.redeclared_element()?;
            let constraint = if self.tok() == Tok::Constrainedby {
                Some(self.constraining_clause()?)
            } else {
                None
            };
            return Ok(ast::Argument::Redeclaration(ast::ElementRedeclaration {
                redeclare: false,
                each,
                is_final,
                replaceable: true,
                element,
                constraint,
                span: self.sp(s),
            }));
        }
        let name = self.name()?;
        let modification = self.opt_modification()?;
        let description = self.description_string()?;
        Ok(ast::Argument::Modification(ast::ElementModification {
            each,
            is_final,
            name,
            modification,
            description,
            span: self.sp(s),
        }))
    }

    /// A short class definition or a component-clause1 (one declaration).
    fn redeclared_element(&mut self) -> R<ast::RedeclaredElement> {
        let s = self.start();
        if starts_class(self.tok()) {
            if self.tok() == Tok::Encapsulated {
                return Err(Bail);
            }
            let (partial, purity, kind) = self.class_prefixes()?;
            let (name, body) = self.class_specifier(true)?;
            return Ok(ast::RedeclaredElement::Class(Box::new(ast::ClassDef {
                encapsulated: false,
                partial,
                purity,
                kind,
                name,
                body,
                span: self.sp(s),
            })));
        }
        let prefix = self.type_prefix();
        let type_name = self.type_specifier()?;
        let ds = self.start();
        let name = self.ident()?;
        let subscripts = if self.tok() == Tok::LBracket {
            Some(self.array_subscripts()?.0)
        } else {
            None
        };
        let modification = self.opt_modification()?;
        let description = self.description()?;
        let component = ast::ComponentDecl {
            name,
            subscripts,
            modification,
            condition: None,
            description,
            span: self.sp(ds),
        };
        Ok(ast::RedeclaredElement::Component(ast::ComponentClause {
            prefix,
            type_name,
            subscripts: None,
            components: vec![component],
            span: self.sp(s),
        }))
    }

    // ── Descriptions ─────────────────────────────────────────────────────

    fn description_string(&mut self) -> R<Vec<ast::StringLit>> {
        let mut v = Vec::new();
        if self.tok() == Tok::String {
            v.push(self.string_lit()?);
            while self.eat(Tok::Plus) {
                v.push(self.string_lit()?);
            }
        }
        Ok(v)
    }

    fn description(&mut self) -> R<ast::Description> {
        let strings = self.description_string()?;
        let annotation = if self.tok() == Tok::Annotation {
            Some(self.annotation()?)
        } else {
            None
        };
        Ok(ast::Description {
            strings,
            annotation,
        })
    }

    fn annotation(&mut self) -> R<ast::Annotation> {
        let s = self.expect(Tok::Annotation)?.start;
        let modification = self.class_modification(false)?;
        Ok(ast::Annotation {
            modification,
            span: self.sp(s),
        })
    }

    // ── Equations ────────────────────────────────────────────────────────

    fn equation_list(&mut self) -> R<Vec<ast::Equation>> {
        let mut out = Vec::new();
        while !ends_equations(self.tok()) {
            out.push(self.equation()?);
            self.expect(Tok::Semi)?;
        }
        Ok(out)
    }

    fn connect_clause(&mut self) -> R<(ast::ComponentRef, ast::ComponentRef)> {
        self.expect(Tok::Connect)?;
        self.expect(Tok::LParen)?;
        let (from, _) = self.component_reference()?;
        self.expect(Tok::Comma)?;
        let (to, _) = self.component_reference()?;
        self.expect(Tok::RParen)?;
        Ok((from, to))
    }

    fn equation(&mut self) -> R<ast::Equation> {
        self.enter()?;
        let s = self.start();
        let kind = match self.tok() {
            Tok::If => {
                self.bump();
                let branches = self.equation_branches(Tok::Elseif)?;
                let else_branch = if self.eat(Tok::Else) {
                    Some(self.equation_list()?)
                } else {
                    None
                };
                self.expect(Tok::End)?;
                self.expect(Tok::If)?;
                ast::EquationKind::If {
                    branches,
                    else_branch,
                }
            }
            Tok::For => {
                self.bump();
                let indices = self.for_indices()?.0;
                self.expect(Tok::Loop)?;
                let body = self.equation_list()?;
                self.expect(Tok::End)?;
                self.expect(Tok::For)?;
                ast::EquationKind::For { indices, body }
            }
            Tok::Connect => {
                let (from, to) = self.connect_clause()?;
                ast::EquationKind::Connect { from, to }
            }
            Tok::When => {
                self.bump();
                let branches = self.equation_branches(Tok::Elsewhen)?;
                self.expect(Tok::End)?;
                self.expect(Tok::When)?;
                ast::EquationKind::When { branches }
            }
            Tok::Ident | Tok::QIdent | Tok::Dot => {
                // A call equation, or a simple equation whose left side
                // starts with a component reference or a call.
                let (cr, hc) = self.component_reference()?;
                let first = if self.tok() == Tok::LParen {
                    let (arguments, ha) = self.function_call_args()?;
                    if matches!(self.tok(), Tok::Semi | Tok::String | Tok::Annotation) {
                        let kind = ast::EquationKind::Call {
                            function: cr,
                            arguments,
                        };
                        return self.finish_equation(kind, s);
                    }
                    let h = 1 + hc.max(ha);
                    self.mk(
                        ast::ExprKind::Call {
                            function: ast::CallTarget::Ref(cr),
                            arguments,
                        },
                        s,
                        h,
                    )?
                } else {
                    self.mk(ast::ExprKind::Ref(cr), s, 1 + hc)?
                };
                let lhs = self.simple_expression(Some(first))?.e;
                self.expect(Tok::Equals)?;
                let rhs = self.expression()?.e;
                ast::EquationKind::Simple { lhs, rhs }
            }
            _ => {
                let lhs = self.simple_expression(None)?.e;
                self.expect(Tok::Equals)?;
                let rhs = self.expression()?.e;
                ast::EquationKind::Simple { lhs, rhs }
            }
        };
        self.finish_equation(kind, s)
    }

    fn finish_equation(&mut self, kind: ast::EquationKind, s: u32) -> R<ast::Equation> {
        let description = self.description()?;
        self.leave();
        Ok(ast::Equation {
            kind,
            description,
            span: self.sp(s),
        })
    }

    fn statement_list(&mut self) -> R<Vec<ast::Statement>> {
        let mut out = Vec::new();
        while starts_statement(self.tok()) {
            out.push(self.statement()?);
            self.expect(Tok::Semi)?;
        }
        Ok(out)
    }

    /// `cond then equations` once, then again after each `more`
    /// (`elseif`, `elsewhen`).
    fn equation_branches(&mut self, more: Tok) -> R<Vec<ast::EquationBranch>> {
        let mut branches = Vec::new();
        loop {
            let condition = self.expression()?.e;
            self.expect(Tok::Then)?;
            let body = self.equation_list()?;
            branches.push(ast::EquationBranch { condition, body });
            if !self.eat(more) {
                break;
            }
        }
        Ok(branches)
    }

    fn statement_branches(&mut self, more: Tok) -> R<Vec<ast::StatementBranch>> {
        let mut branches = Vec::new();
        loop {
            let condition = self.expression()?.e;
            self.expect(Tok::Then)?;
            let body = self.statement_list()?;
            branches.push(ast::StatementBranch { condition, body });
            if !self.eat(more) {
                break;
            }
        }
        Ok(branches)
    }

    fn statement(&mut self) -> R<ast::Statement> {
        self.enter()?;
        let s = self.start();
        let kind = match self.tok() {
            Tok::Break => {
                self.bump();
                ast::StatementKind::Break
            }
            Tok::Return => {
                self.bump();
                ast::StatementKind::Return
            }
            Tok::If => {
                self.bump();
                let branches = self.statement_branches(Tok::Elseif)?;
                let else_branch = if self.eat(Tok::Else) {
                    Some(self.statement_list()?)
                } else {
                    None
                };
                self.expect(Tok::End)?;
                self.expect(Tok::If)?;
                ast::StatementKind::If {
                    branches,
                    else_branch,
                }
            }
            Tok::For => {
                self.bump();
                let indices = self.for_indices()?.0;
                self.expect(Tok::Loop)?;
                let body = self.statement_list()?;
                self.expect(Tok::End)?;
                self.expect(Tok::For)?;
                ast::StatementKind::For { indices, body }
            }
            Tok::While => {
                self.bump();
                let condition = self.expression()?.e;
                self.expect(Tok::Loop)?;
                let body = self.statement_list()?;
                self.expect(Tok::End)?;
                self.expect(Tok::While)?;
                ast::StatementKind::While { condition, body }
            }
            Tok::When => {
                self.bump();
                let branches = self.statement_branches(Tok::Elsewhen)?;
                self.expect(Tok::End)?;
                self.expect(Tok::When)?;
                ast::StatementKind::When { branches }
            }
            Tok::LParen => {
                let (targets, _) = self.output_list()?;
                self.expect(Tok::Assign)?;
                let (function, _) = self.component_reference()?;
                if self.tok() != Tok::LParen {
                    return Err(Bail);
                }
                let (arguments, _) = self.function_call_args()?;
                ast::StatementKind::MultiAssignment {
                    targets,
                    function,
                    arguments,
                }
            }
            _ => {
                let (target, _) = self.component_reference()?;
                if self.eat(Tok::Assign) {
                    let value = self.expression()?.e;
                    ast::StatementKind::Assignment { target, value }
                } else if self.tok() == Tok::LParen {
                    let (arguments, _) = self.function_call_args()?;
                    ast::StatementKind::Call {
                        function: target,
                        arguments,
                    }
                } else {
                    return Err(Bail);
                }
            }
        };
        let description = self.description()?;
        self.leave();
        Ok(ast::Statement {
            kind,
            description,
            span: self.sp(s),
        })
    }

    fn for_indices(&mut self) -> R<(Vec<ast::ForIndex>, u32)> {
        let mut out = Vec::new();
        let mut h = 0;
        loop {
            let s = self.start();
            let name = self.ident()?;
            let range = if self.eat(Tok::In) {
                let r = self.expression()?;
                h = h.max(r.h);
                Some(r.e)
            } else {
                None
            };
            out.push(ast::ForIndex {
                name,
                range,
                span: self.sp(s),
            });
            if !self.eat(Tok::Comma) {
                break;
            }
        }
        Ok((out, h))
    }

    // ── Expressions ──────────────────────────────────────────────────────

    /// An expression node from `start` to the last token taken, `h` levels
    /// high; gives up where the lowering would report EP006.
    fn mk(&self, kind: ast::ExprKind, start: u32, h: u32) -> R<E> {
        self.node(kind, self.sp(start), h)
    }

    /// An expression node with its span, `h` levels high; gives up where
    /// the lowering would report EP006.
    fn node(&self, kind: ast::ExprKind, span: Span, h: u32) -> R<E> {
        if self.depth + h > MAX_DEPTH {
            return Err(Bail);
        }
        Ok(E {
            e: ast::Expr { kind, span },
            h,
        })
    }

    fn binary(&self, op: ast::BinaryOp, l: E, r: E) -> R<E> {
        let span = Span {
            file: self.file,
            start: l.e.span.start,
            end: r.e.span.end,
        };
        let h = 1 + l.h.max(r.h);
        self.node(
            ast::ExprKind::Binary {
                op,
                lhs: Box::new(l.e),
                rhs: Box::new(r.e),
            },
            span,
            h,
        )
    }

    fn expression(&mut self) -> R<E> {
        self.nest += 1;
        if self.depth + self.nest >= NEST_LIMIT || self.deep_stack() {
            return Err(Bail);
        }
        let r = if self.tok() == Tok::If {
            self.if_expression()
        } else {
            self.simple_expression(None)
        };
        self.nest -= 1;
        r
    }

    fn if_expression(&mut self) -> R<E> {
        let s = self.bump().start;
        let mut branches = Vec::new();
        let mut h = 0;
        loop {
            let c = self.expression()?;
            self.expect(Tok::Then)?;
            let t = self.expression()?;
            h = h.max(c.h).max(t.h);
            branches.push((c.e, t.e));
            if !self.eat(Tok::Elseif) {
                break;
            }
        }
        self.expect(Tok::Else)?;
        let e = self.expression()?;
        let h = 1 + h.max(e.h);
        self.mk(
            ast::ExprKind::If {
                branches,
                else_value: Box::new(e.e),
            },
            s,
            h,
        )
    }

    /// `_simple_expression`: a logical expression or a range of two or
    /// three; `first` is a primary already read (an equation's start).
    fn simple_expression(&mut self, first: Option<E>) -> R<E> {
        let a = self.logical(first)?;
        if self.tok() != Tok::Colon {
            return Ok(a);
        }
        self.bump();
        let b = self.logical(None)?;
        let (step, stop, h) = if self.eat(Tok::Colon) {
            let c = self.logical(None)?;
            let h = a.h.max(b.h).max(c.h);
            (Some(Box::new(b.e)), c, h)
        } else {
            let h = a.h.max(b.h);
            (None, b, h)
        };
        let span = Span {
            file: self.file,
            start: a.e.span.start,
            end: stop.e.span.end,
        };
        self.node(
            ast::ExprKind::Range {
                start: Box::new(a.e),
                step,
                stop: Box::new(stop.e),
            },
            span,
            1 + h,
        )
    }

    /// `_logical_expression`, by operator precedence rather than a call
    /// per level (the stack stays small): `or` 1, `and` 2 (left), `not` 3
    /// (prefix of a relation), relations 4 (not associative), `+ - .+ .-`
    /// 5 (left; as a prefix, of the first term of an arithmetic
    /// expression), `* / .* ./` 6 (left), `^ .^` (a primary to a primary,
    /// in [`Parser::factor`]) — the productions of MLS A.2.7 and the
    /// grammar's. `first` is a primary already read.
    fn logical(&mut self, mut first: Option<E>) -> R<E> {
        let mut ops: SmallVec<[Pending; 6]> = SmallVec::new();
        let mut vals: SmallVec<[E; 3]> = SmallVec::new();
        // The level of the operator before the next operand (0: none).
        let mut prev = 0u8;
        loop {
            if first.is_none() {
                if prev <= 2 && self.tok() == Tok::Not {
                    let start = self.bump().start;
                    ops.push(Pending {
                        op: Op::Unary(ast::UnaryOp::Not),
                        level: 3,
                        start,
                    });
                    prev = 3;
                }
                if prev <= 4
                    && let Some(op) = unary_op(self.tok())
                {
                    let start = self.bump().start;
                    ops.push(Pending {
                        op: Op::Unary(op),
                        level: 5,
                        start,
                    });
                }
            }
            let operand = self.factor(first.take())?;
            let Some(op) = binary_op(self.tok()) else {
                if ops.is_empty() && vals.is_empty() {
                    // A lone factor, the usual case: no stack traffic.
                    return Ok(operand);
                }
                vals.push(operand);
                break;
            };
            vals.push(operand);
            let level = op.precedence();
            while let Some(top) = ops.last() {
                if top.level < level {
                    break;
                }
                if top.level == 4 && level == 4 {
                    // `a < b < c`: relations do not chain.
                    return Err(Bail);
                }
                let top = *top;
                ops.pop();
                self.reduce(&mut vals, top)?;
            }
            let start = self.bump().start;
            ops.push(Pending {
                op: Op::Binary(op),
                level,
                start,
            });
            prev = level;
        }
        while let Some(top) = ops.pop() {
            self.reduce(&mut vals, top)?;
        }
        match (vals.pop(), vals.is_empty()) {
            (Some(v), true) => Ok(v),
            _ => Err(Bail),
        }
    }

    fn reduce(&self, vals: &mut SmallVec<[E; 3]>, p: Pending) -> R<()> {
        let e = match p.op {
            Op::Binary(op) => {
                let r = vals.pop().ok_or(Bail)?;
                let l = vals.pop().ok_or(Bail)?;
                self.binary(op, l, r)?
            }
            Op::Unary(op) => {
                let x = vals.pop().ok_or(Bail)?;
                let span = Span {
                    file: self.file,
                    start: p.start,
                    end: x.e.span.end,
                };
                self.node(
                    ast::ExprKind::Unary {
                        op,
                        operand: Box::new(x.e),
                    },
                    span,
                    1 + x.h,
                )?
            }
        };
        vals.push(e);
        Ok(())
    }

    /// `_factor`: a primary, or a primary to the power of a primary.
    fn factor(&mut self, first: Option<E>) -> R<E> {
        let p = match first {
            Some(p) => p,
            None => self.primary()?,
        };
        let op = match self.tok() {
            Tok::Caret => ast::BinaryOp::Pow,
            Tok::DotCaret => ast::BinaryOp::ElemPow,
            _ => return Ok(p),
        };
        self.bump();
        let q = self.primary()?;
        self.binary(op, p, q)
    }

    fn primary(&mut self) -> R<E> {
        let t = self.toks[self.pos];
        let s = t.start;
        match t.kind {
            Tok::Number => {
                self.bump();
                let kind = number(self.slice(t))?;
                self.mk(kind, s, 1)
            }
            Tok::String => {
                let lit = self.string_lit()?;
                self.mk(ast::ExprKind::String(lit), s, 1)
            }
            Tok::True | Tok::False => {
                self.bump();
                self.mk(ast::ExprKind::Bool(t.kind == Tok::True), s, 1)
            }
            Tok::End => {
                self.bump();
                self.mk(ast::ExprKind::End, s, 1)
            }
            Tok::Der | Tok::Initial | Tok::Pure => self.builtin_call(t),
            Tok::Ident | Tok::QIdent | Tok::Dot => self.reference_or_call(),
            Tok::LParen => self.parenthesized(),
            Tok::LBracket => self.matrix(),
            Tok::LBrace => self.array(),
            _ => Err(Bail),
        }
    }

    fn builtin_call(&mut self, t: Token) -> R<E> {
        self.bump();
        let name = ast::Ident {
            name: self.slice(t).to_string(),
            span: self.tspan(t),
        };
        if self.tok() != Tok::LParen {
            return Err(Bail);
        }
        let (arguments, ha) = self.function_call_args()?;
        self.mk(
            ast::ExprKind::Call {
                function: ast::CallTarget::Builtin(name),
                arguments,
            },
            t.start,
            1 + ha,
        )
    }

    fn reference_or_call(&mut self) -> R<E> {
        let s = self.start();
        let (cr, hc) = self.component_reference()?;
        if self.tok() == Tok::LParen {
            let (arguments, ha) = self.function_call_args()?;
            self.mk(
                ast::ExprKind::Call {
                    function: ast::CallTarget::Ref(cr),
                    arguments,
                },
                s,
                1 + hc.max(ha),
            )
        } else {
            self.mk(ast::ExprKind::Ref(cr), s, 1 + hc)
        }
    }

    /// `parenthesized_expression`: `(e)` is `e` with the parentheses' span
    /// (the lowering keeps no node for them), anything else a tuple.
    fn parenthesized(&mut self) -> R<E> {
        let s = self.start();
        let (list, hl) = self.output_list()?;
        let list_span = self.sp(s);
        let mut h = hl;
        let base = if list.len() == 1 && list[0].is_some() {
            list.into_iter().next().flatten().ok_or(Bail)?
        } else {
            ast::Expr {
                kind: ast::ExprKind::Tuple(list),
                span: list_span,
            }
        };
        let kind = if self.tok() == Tok::LBracket {
            let (subscripts, hs) = self.array_subscripts()?;
            h = h.max(hs);
            ast::ExprKind::Subscripted {
                base: Box::new(base),
                subscripts,
            }
        } else if self.tok() == Tok::Dot && is_ident(self.peek(1)) {
            self.bump();
            let member = self.ident()?;
            ast::ExprKind::Member {
                base: Box::new(base),
                member,
            }
        } else {
            base.kind
        };
        self.mk(kind, s, 1 + h)
    }

    fn matrix(&mut self) -> R<E> {
        let s = self.bump().start;
        let mut rows = Vec::new();
        let mut h = 0;
        loop {
            let (row, hr) = self.expression_list()?;
            h = h.max(hr);
            rows.push(row);
            if !self.eat(Tok::Semi) {
                break;
            }
        }
        self.expect(Tok::RBracket)?;
        self.mk(ast::ExprKind::Matrix(rows), s, 1 + h)
    }

    fn array(&mut self) -> R<E> {
        let s = self.bump().start;
        let first = self.expression()?;
        if self.eat(Tok::For) {
            let (indices, hi) = self.for_indices()?;
            self.expect(Tok::RBrace)?;
            let h = 1 + first.h.max(hi);
            return self.mk(
                ast::ExprKind::Comprehension {
                    element: Box::new(first.e),
                    indices,
                },
                s,
                h,
            );
        }
        let mut h = first.h;
        let mut elements = vec![first.e];
        while self.eat(Tok::Comma) {
            let e = self.expression()?;
            h = h.max(e.h);
            elements.push(e.e);
        }
        self.expect(Tok::RBrace)?;
        self.mk(ast::ExprKind::Array(elements), s, 1 + h)
    }

    /// `output-expression-list` in parentheses: an omitted element is a
    /// comma with no expression before it.
    fn output_list(&mut self) -> R<(Vec<Option<ast::Expr>>, u32)> {
        self.expect(Tok::LParen)?;
        let mut out = Vec::new();
        let mut h = 0;
        if self.eat(Tok::RParen) {
            return Ok((out, h));
        }
        loop {
            let current = if matches!(self.tok(), Tok::Comma | Tok::RParen) {
                None
            } else {
                let e = self.expression()?;
                h = h.max(e.h);
                Some(e.e)
            };
            out.push(current);
            if !self.eat(Tok::Comma) {
                break;
            }
        }
        self.expect(Tok::RParen)?;
        Ok((out, h))
    }

    /// `expression-list`: one or more expressions separated by commas.
    fn expression_list(&mut self) -> R<(Vec<ast::Expr>, u32)> {
        let first = self.expression()?;
        let mut h = first.h;
        let mut out = vec![first.e];
        while self.eat(Tok::Comma) {
            let e = self.expression()?;
            h = h.max(e.h);
            out.push(e.e);
        }
        Ok((out, h))
    }

    fn function_call_args(&mut self) -> R<(ast::CallArguments, u32)> {
        let s = self.expect(Tok::LParen)?.start;
        let mut args = ast::CallArguments::default();
        let mut h = 0;
        if self.tok() != Tok::RParen {
            loop {
                if is_ident(self.tok()) && self.peek(1) == Tok::Equals {
                    let (named, hn) = self.named_argument()?;
                    h = h.max(hn);
                    args.named.push(named);
                } else {
                    if !args.named.is_empty() {
                        // A positional argument after a named one.
                        return Err(Bail);
                    }
                    if self.tok() == Tok::Function {
                        let e = self.partial_application()?;
                        h = h.max(e.h);
                        args.positional.push(e.e);
                    } else {
                        let e = self.expression()?;
                        h = h.max(e.h);
                        let only = args.positional.is_empty();
                        args.positional.push(e.e);
                        if only && self.eat(Tok::For) {
                            let (indices, hi) = self.for_indices()?;
                            h = h.max(hi);
                            args.iterators = Some(indices);
                            break;
                        }
                    }
                }
                if !self.eat(Tok::Comma) {
                    break;
                }
            }
        }
        self.expect(Tok::RParen)?;
        args.span = Some(self.sp(s));
        Ok((args, h))
    }

    fn named_argument(&mut self) -> R<(ast::NamedArgument, u32)> {
        let s = self.start();
        let name = self.ident()?;
        self.expect(Tok::Equals)?;
        let value = if self.tok() == Tok::Function {
            self.partial_application()?
        } else {
            self.expression()?
        };
        Ok((
            ast::NamedArgument {
                name,
                value: value.e,
                span: self.sp(s),
            },
            value.h,
        ))
    }

    fn partial_application(&mut self) -> R<E> {
        let s = self.expect(Tok::Function)?.start;
        let function = self.type_specifier()?;
        self.expect(Tok::LParen)?;
        let mut arguments = Vec::new();
        let mut h = 0;
        if self.tok() != Tok::RParen {
            loop {
                let (a, ha) = self.named_argument()?;
                h = h.max(ha);
                arguments.push(a);
                if !self.eat(Tok::Comma) {
                    break;
                }
            }
        }
        self.expect(Tok::RParen)?;
        self.mk(
            ast::ExprKind::PartialApplication {
                function,
                arguments,
            },
            s,
            1 + h,
        )
    }

    fn array_subscripts(&mut self) -> R<(Vec<ast::Subscript>, u32)> {
        self.expect(Tok::LBracket)?;
        let mut out = Vec::new();
        let mut h = 0;
        loop {
            if self.tok() == Tok::Colon {
                let t = self.bump();
                out.push(ast::Subscript::Colon {
                    span: self.tspan(t),
                });
            } else {
                let e = self.expression()?;
                h = h.max(e.h);
                out.push(ast::Subscript::Expr(e.e));
            }
            if !self.eat(Tok::Comma) {
                break;
            }
        }
        self.expect(Tok::RBracket)?;
        Ok((out, h))
    }

    // ── Names ────────────────────────────────────────────────────────────

    fn name(&mut self) -> R<ast::Name> {
        let s = self.start();
        let mut parts = vec![self.ident()?];
        while self.tok() == Tok::Dot && is_ident(self.peek(1)) {
            self.bump();
            parts.push(self.ident()?);
        }
        Ok(ast::Name {
            global: false,
            parts,
            span: self.sp(s),
        })
    }

    fn type_specifier(&mut self) -> R<ast::Name> {
        let s = self.start();
        let global = self.eat(Tok::Dot);
        let mut name = self.name()?;
        name.global = global;
        name.span = self.sp(s);
        Ok(name)
    }

    /// A component reference and the height of its subscripts' expressions.
    fn component_reference(&mut self) -> R<(ast::ComponentRef, u32)> {
        let s = self.start();
        let global = self.eat(Tok::Dot);
        let mut parts = Vec::new();
        let mut h = 0;
        loop {
            let name = self.ident()?;
            let subscripts = if self.tok() == Tok::LBracket {
                let (v, hs) = self.array_subscripts()?;
                h = h.max(hs);
                Some(v)
            } else {
                None
            };
            parts.push(ast::RefPart { name, subscripts });
            if self.tok() == Tok::Dot && is_ident(self.peek(1)) {
                self.bump();
            } else {
                break;
            }
        }
        Ok((
            ast::ComponentRef {
                global,
                parts,
                span: self.sp(s),
            },
            h,
        ))
    }
}

/// An operator waiting for its right operand in [`Parser::logical`].
#[derive(Clone, Copy)]
struct Pending {
    op: Op,
    level: u8,
    start: u32,
}

#[derive(Clone, Copy)]
enum Op {
    Binary(ast::BinaryOp),
    Unary(ast::UnaryOp),
}

fn unary_op(t: Tok) -> Option<ast::UnaryOp> {
    Some(match t {
        Tok::Plus => ast::UnaryOp::Plus,
        Tok::Minus => ast::UnaryOp::Minus,
        Tok::DotPlus => ast::UnaryOp::ElemPlus,
        Tok::DotMinus => ast::UnaryOp::ElemMinus,
        _ => return None,
    })
}

/// The binary operators of [`Parser::logical`] (not `^`, see
/// [`Parser::factor`]).
fn binary_op(t: Tok) -> Option<ast::BinaryOp> {
    use ast::BinaryOp as B;
    Some(match t {
        Tok::Or => B::Or,
        Tok::And => B::And,
        Tok::Lt => B::Lt,
        Tok::Le => B::Le,
        Tok::Gt => B::Gt,
        Tok::Ge => B::Ge,
        Tok::EqEq => B::Eq,
        Tok::Ne => B::Ne,
        Tok::Plus => B::Add,
        Tok::Minus => B::Sub,
        Tok::DotPlus => B::ElemAdd,
        Tok::DotMinus => B::ElemSub,
        Tok::Star => B::Mul,
        Tok::Slash => B::Div,
        Tok::DotStar => B::ElemMul,
        Tok::DotSlash => B::ElemDiv,
        _ => return None,
    })
}

/// UNSIGNED-NUMBER (MLS 2.4.1) as the lowering reads it; a literal the
/// lowering reports (EP004) gives up.
fn number(text: &str) -> R<ast::ExprKind> {
    if text.bytes().all(|b| b.is_ascii_digit()) {
        return text
            .parse::<u64>()
            .map(ast::ExprKind::Integer)
            .map_err(|_| Bail);
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(ast::ExprKind::Real(v)),
        _ => Err(Bail),
    }
}
