//! Moving every span of an AST part by a byte offset: a part reused from
//! the previous lowering of an edited file (see `reuse.rs`) sits `delta`
//! bytes later (or earlier) in the new text.
//!
//! Every struct is destructured completely (no `..`), so a field added to
//! the AST does not compile here until it is shifted too.

use causa_base::{Diagnostic, Label, Span};
use causa_ir::ast;

pub(crate) trait Shift {
    fn shift(&mut self, delta: i64);
}

impl Shift for Span {
    fn shift(&mut self, delta: i64) {
        // Reused parts lie inside both texts, so the results are in range.
        self.start = (i64::from(self.start) + delta) as u32;
        self.end = (i64::from(self.end) + delta) as u32;
    }
}

impl<T: Shift> Shift for Option<T> {
    fn shift(&mut self, delta: i64) {
        if let Some(x) = self {
            x.shift(delta);
        }
    }
}

impl<T: Shift> Shift for Vec<T> {
    fn shift(&mut self, delta: i64) {
        for x in self {
            x.shift(delta);
        }
    }
}

impl<T: Shift> Shift for Box<T> {
    fn shift(&mut self, delta: i64) {
        (**self).shift(delta);
    }
}

impl<A: Shift, B: Shift> Shift for (A, B) {
    fn shift(&mut self, delta: i64) {
        self.0.shift(delta);
        self.1.shift(delta);
    }
}

/// Types that hold no span.
macro_rules! no_spans {
    ($($t:ty),* $(,)?) => {
        $(impl Shift for $t {
            fn shift(&mut self, _: i64) {}
        })*
    };
}

no_spans!(
    bool,
    u64,
    f64,
    String,
    ast::ClassKind,
    ast::Purity,
    ast::Causality,
    ast::TypePrefix,
    ast::ElementPrefixes,
    ast::UnaryOp,
    ast::BinaryOp,
);

/// Structs: every field, named exhaustively.
macro_rules! shift_struct {
    ($($t:ident { $($f:ident),* $(,)? })*) => {
        $(impl Shift for ast::$t {
            fn shift(&mut self, delta: i64) {
                let ast::$t { $($f),* } = self;
                $($f.shift(delta);)*
            }
        })*
    };
}

shift_struct! {
    Ident { name, span }
    Name { global, parts, span }
    ClassDef { encapsulated, partial, purity, kind, name, body, span }
    LongClass { extends, description, composition, end_name }
    ExtendsSpecifier { modification }
    ShortClass { base_prefix, base, subscripts, modification, description }
    EnumerationClass { literals, description }
    EnumLiteral { name, description, span }
    DerClass { function, variables, description }
    Composition { elements, sections, external, annotation }
    External { language, call, annotation, span }
    ExternalCall { output, function, arguments, span }
    Import { kind, description, span }
    Extends { base, modification, annotation, span }
    ClassElement { prefixes, class, constraint, span }
    ComponentElement { prefixes, clause, constraint, span }
    Constraint { base, modification, description, span }
    ComponentClause { prefix, type_name, subscripts, components, span }
    ComponentDecl { name, subscripts, modification, condition, description, span }
    Modification { class_modification, value, span }
    ModificationValue { assign, value }
    ClassModification { arguments, span }
    ElementModification { each, is_final, name, modification, description, span }
    ElementRedeclaration { redeclare, each, is_final, replaceable, element, constraint, span }
    Description { strings, annotation }
    Annotation { modification, span }
    StringLit { raw, span }
    Equation { kind, description, span }
    EquationBranch { condition, body }
    Statement { kind, description, span }
    StatementBranch { condition, body }
    ForIndex { name, range, span }
    Expr { kind, span }
    CallArguments { positional, named, iterators, span }
    NamedArgument { name, value, span }
    ComponentRef { global, parts, span }
    RefPart { name, subscripts }
}

impl Shift for ast::ClassBody {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::ClassBody::Long(x) => x.shift(delta),
            ast::ClassBody::Short(x) => x.shift(delta),
            ast::ClassBody::Enumeration(x) => x.shift(delta),
            ast::ClassBody::Der(x) => x.shift(delta),
        }
    }
}

impl Shift for ast::Section {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::Section::Public { elements, span }
            | ast::Section::Protected { elements, span } => {
                elements.shift(delta);
                span.shift(delta);
            }
            ast::Section::Equation {
                initial: _,
                equations,
                span,
            } => {
                equations.shift(delta);
                span.shift(delta);
            }
            ast::Section::Algorithm {
                initial: _,
                statements,
                span,
            } => {
                statements.shift(delta);
                span.shift(delta);
            }
        }
    }
}

impl Shift for ast::Element {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::Element::Import(x) => x.shift(delta),
            ast::Element::Extends(x) => x.shift(delta),
            ast::Element::Class(x) => x.shift(delta),
            ast::Element::Component(x) => x.shift(delta),
        }
    }
}

impl Shift for ast::ImportKind {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::ImportKind::Qualified(name) | ast::ImportKind::Unqualified(name) => {
                name.shift(delta);
            }
            ast::ImportKind::Renaming { alias, name } => {
                alias.shift(delta);
                name.shift(delta);
            }
            ast::ImportKind::Multiple { name, imports } => {
                name.shift(delta);
                imports.shift(delta);
            }
        }
    }
}

impl Shift for ast::ModificationExpr {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::ModificationExpr::Expr(e) => e.shift(delta),
            ast::ModificationExpr::Break { span } => span.shift(delta),
        }
    }
}

impl Shift for ast::Argument {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::Argument::Modification(x) => x.shift(delta),
            ast::Argument::Redeclaration(x) => x.shift(delta),
            ast::Argument::Break(x) => x.shift(delta),
        }
    }
}

impl Shift for ast::RedeclaredElement {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::RedeclaredElement::Class(x) => x.shift(delta),
            ast::RedeclaredElement::Component(x) => x.shift(delta),
        }
    }
}

impl Shift for ast::InheritanceBreak {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::InheritanceBreak::Element(x) => x.shift(delta),
            ast::InheritanceBreak::Connect { from, to, span } => {
                from.shift(delta);
                to.shift(delta);
                span.shift(delta);
            }
        }
    }
}

impl Shift for ast::EquationKind {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::EquationKind::Simple { lhs, rhs } => {
                lhs.shift(delta);
                rhs.shift(delta);
            }
            ast::EquationKind::If {
                branches,
                else_branch,
            } => {
                branches.shift(delta);
                else_branch.shift(delta);
            }
            ast::EquationKind::For { indices, body } => {
                indices.shift(delta);
                body.shift(delta);
            }
            ast::EquationKind::Connect { from, to } => {
                from.shift(delta);
                to.shift(delta);
            }
            ast::EquationKind::When { branches } => branches.shift(delta),
            ast::EquationKind::Call {
                function,
                arguments,
            } => {
                function.shift(delta);
                arguments.shift(delta);
            }
        }
    }
}

impl Shift for ast::StatementKind {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::StatementKind::Assignment { target, value } => {
                target.shift(delta);
                value.shift(delta);
            }
            ast::StatementKind::Call {
                function,
                arguments,
            } => {
                function.shift(delta);
                arguments.shift(delta);
            }
            ast::StatementKind::MultiAssignment {
                targets,
                function,
                arguments,
            } => {
                targets.shift(delta);
                function.shift(delta);
                arguments.shift(delta);
            }
            ast::StatementKind::Break | ast::StatementKind::Return => {}
            ast::StatementKind::If {
                branches,
                else_branch,
            } => {
                branches.shift(delta);
                else_branch.shift(delta);
            }
            ast::StatementKind::For { indices, body } => {
                indices.shift(delta);
                body.shift(delta);
            }
            ast::StatementKind::While { condition, body } => {
                condition.shift(delta);
                body.shift(delta);
            }
            ast::StatementKind::When { branches } => branches.shift(delta),
        }
    }
}

impl Shift for ast::ExprKind {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::ExprKind::Integer(_)
            | ast::ExprKind::Real(_)
            | ast::ExprKind::Bool(_)
            | ast::ExprKind::End => {}
            ast::ExprKind::String(s) => s.shift(delta),
            ast::ExprKind::Ref(r) => r.shift(delta),
            ast::ExprKind::Call {
                function,
                arguments,
            } => {
                function.shift(delta);
                arguments.shift(delta);
            }
            ast::ExprKind::Unary { op: _, operand } => operand.shift(delta),
            ast::ExprKind::Binary { op: _, lhs, rhs } => {
                lhs.shift(delta);
                rhs.shift(delta);
            }
            ast::ExprKind::If {
                branches,
                else_value,
            } => {
                branches.shift(delta);
                else_value.shift(delta);
            }
            ast::ExprKind::Range { start, step, stop } => {
                start.shift(delta);
                step.shift(delta);
                stop.shift(delta);
            }
            ast::ExprKind::Array(items) => items.shift(delta),
            ast::ExprKind::Comprehension { element, indices } => {
                element.shift(delta);
                indices.shift(delta);
            }
            ast::ExprKind::Matrix(rows) => rows.shift(delta),
            ast::ExprKind::Tuple(items) => items.shift(delta),
            ast::ExprKind::Subscripted { base, subscripts } => {
                base.shift(delta);
                subscripts.shift(delta);
            }
            ast::ExprKind::Member { base, member } => {
                base.shift(delta);
                member.shift(delta);
            }
            ast::ExprKind::PartialApplication {
                function,
                arguments,
            } => {
                function.shift(delta);
                arguments.shift(delta);
            }
        }
    }
}

impl Shift for ast::CallTarget {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::CallTarget::Ref(r) => r.shift(delta),
            ast::CallTarget::Builtin(i) => i.shift(delta),
        }
    }
}

impl Shift for ast::Subscript {
    fn shift(&mut self, delta: i64) {
        match self {
            ast::Subscript::Colon { span } => span.shift(delta),
            ast::Subscript::Expr(e) => e.shift(delta),
        }
    }
}

impl Shift for Label {
    fn shift(&mut self, delta: i64) {
        self.span.shift(delta);
    }
}

impl Shift for Diagnostic {
    fn shift(&mut self, delta: i64) {
        self.span.shift(delta);
        self.labels.shift(delta);
    }
}
