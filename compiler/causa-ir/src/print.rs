//! Printing the AST as Modelica text (MLS 3.6 Appendix A).
//!
//! Input: any [`crate::ast`] node. Output: Modelica source text, through
//! `Display` on the nodes that make sense on their own.
//!
//! Invariants:
//! - Round trip: parsing the printed text with our grammar and lowering it
//!   gives back the printed tree, spans aside. The AST keeps no parentheses,
//!   so the printer inserts exactly those the grammar's precedence levels
//!   (MLS A.2.7) need, and keeps every distinction the tree makes (`(a)[1]`
//!   versus `a[1]`, `else if` versus `elseif`, `5.0` versus `5`).
//! - Output is deterministic: two-space indentation, one element, equation
//!   or statement per line, canonical keyword order. Comments and the
//!   original layout are not kept (that is the formatter's job, in
//!   `causa-syntax`).
//! - Printing never fails and never panics, also on partial trees from
//!   erroneous files (the text may then not re-parse).

use crate::ast;
use std::fmt;

/// The grammar's expression levels (MLS A.2.7), loosest first. An
/// expression can stand where a level is required when its own level is at
/// least that level; otherwise it needs parentheses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Level {
    /// `expression`: an if-expression.
    Expression,
    /// `simple-expression`: a range.
    Simple,
    /// `logical-expression`: `or`.
    Or,
    /// `logical-term`: `and`.
    And,
    /// `logical-factor`: `not`.
    Not,
    /// `relation`: `<`, `==`, ... (non-associative).
    Relation,
    /// `arithmetic-expression`: `+`, `-` and unary `+`/`-` at its start.
    Arithmetic,
    /// `term`: `*`, `/`.
    Term,
    /// `factor`: `^` (non-associative).
    Factor,
    /// `primary`.
    Primary,
}

impl Level {
    fn of(expr: &ast::Expr) -> Level {
        match &expr.kind {
            ast::ExprKind::If { .. } => Level::Expression,
            ast::ExprKind::Range { .. } => Level::Simple,
            ast::ExprKind::Unary { op, .. } => match op {
                ast::UnaryOp::Not => Level::Not,
                _ => Level::Arithmetic,
            },
            ast::ExprKind::Binary { op, .. } => Level::of_binary(*op),
            _ => Level::Primary,
        }
    }

    fn of_binary(op: ast::BinaryOp) -> Level {
        match op.precedence() {
            1 => Level::Or,
            2 => Level::And,
            4 => Level::Relation,
            5 => Level::Arithmetic,
            6 => Level::Term,
            _ => Level::Factor,
        }
    }
}

/// The levels a binary operator's left and right operands must have.
fn operand_levels(op: ast::BinaryOp) -> (Level, Level) {
    match Level::of_binary(op) {
        Level::Or => (Level::Or, Level::And),
        Level::And => (Level::And, Level::Not),
        Level::Relation => (Level::Arithmetic, Level::Arithmetic),
        Level::Arithmetic => (Level::Arithmetic, Level::Term),
        Level::Term => (Level::Term, Level::Factor),
        _ => (Level::Primary, Level::Primary),
    }
}

/// Text under construction, with the current indentation depth.
#[derive(Default)]
struct Printer {
    out: String,
    indent: usize,
}

impl Printer {
    fn finish(self) -> String {
        self.out
    }

    fn push(&mut self, s: &str) {
        self.out.push_str(s);
    }

    fn newline(&mut self) {
        self.out.push('\n');
    }

    fn write_indent(&mut self) {
        for _ in 0..self.indent {
            self.out.push_str("  ");
        }
    }

    /// Writes `items` separated by `sep`, each with `each`.
    fn sep<T>(&mut self, items: &[T], sep: &str, mut each: impl FnMut(&mut Printer, &T)) {
        for (i, item) in items.iter().enumerate() {
            if i > 0 {
                self.push(sep);
            }
            each(self, item);
        }
    }

    // ── Names ────────────────────────────────────────────────────────────

    fn ident(&mut self, ident: &ast::Ident) {
        self.push(&ident.name);
    }

    fn name(&mut self, name: &ast::Name) {
        if name.global {
            self.push(".");
        }
        self.sep(&name.parts, ".", Printer::ident);
    }

    fn component_ref(&mut self, cref: &ast::ComponentRef) {
        if cref.global {
            self.push(".");
        }
        self.sep(&cref.parts, ".", |p, part| {
            p.ident(&part.name);
            if let Some(subs) = &part.subscripts {
                p.subscripts(subs);
            }
        });
    }

    fn subscripts(&mut self, subs: &[ast::Subscript]) {
        self.push("[");
        self.sep(subs, ", ", |p, sub| match sub {
            ast::Subscript::Colon { .. } => p.push(":"),
            ast::Subscript::Expr(e) => p.expr(e),
        });
        self.push("]");
    }

    fn string(&mut self, s: &ast::StringLit) {
        self.push("\"");
        self.push(&s.raw);
        self.push("\"");
    }

    /// ` "a" + "b"`, or nothing.
    fn description_strings(&mut self, strings: &[ast::StringLit]) {
        if strings.is_empty() {
            return;
        }
        self.push(" ");
        self.sep(strings, " + ", Printer::string);
    }

    /// ` "a" + "b" annotation(...)`, or nothing.
    fn description(&mut self, d: &ast::Description) {
        self.description_strings(&d.strings);
        if let Some(a) = &d.annotation {
            self.push(" ");
            self.annotation(a);
        }
    }

    fn annotation(&mut self, a: &ast::Annotation) {
        self.push("annotation");
        self.class_modification(&a.modification);
    }

    // ── Expressions ──────────────────────────────────────────────────────

    /// An expression where the grammar allows any `expression`.
    fn expr(&mut self, e: &ast::Expr) {
        self.expr_at(e, Level::Expression);
    }

    /// An expression where the grammar requires `level`, parenthesized if
    /// it binds more loosely.
    fn expr_at(&mut self, e: &ast::Expr, level: Level) {
        if Level::of(e) < level {
            self.push("(");
            self.expr_bare(e);
            self.push(")");
        } else {
            self.expr_bare(e);
        }
    }

    fn expr_bare(&mut self, e: &ast::Expr) {
        match &e.kind {
            ast::ExprKind::Integer(n) => self.push(&n.to_string()),
            ast::ExprKind::Real(x) => self.real(*x),
            ast::ExprKind::String(s) => self.string(s),
            ast::ExprKind::Bool(b) => self.push(if *b { "true" } else { "false" }),
            ast::ExprKind::Ref(cref) => self.component_ref(cref),
            ast::ExprKind::Call {
                function,
                arguments,
            } => {
                match function {
                    ast::CallTarget::Ref(cref) => self.component_ref(cref),
                    ast::CallTarget::Builtin(id) => self.ident(id),
                }
                self.call_arguments(arguments);
            }
            ast::ExprKind::Unary { op, operand } => {
                self.push(op.symbol());
                let level = match op {
                    ast::UnaryOp::Not => {
                        self.push(" ");
                        Level::Relation
                    }
                    _ => Level::Term,
                };
                self.expr_at(operand, level);
            }
            ast::ExprKind::Binary { op, lhs, rhs } => {
                let (left, right) = operand_levels(*op);
                self.expr_at(lhs, left);
                // `^` is written tight as in the MSL; the others are spaced,
                // which also keeps `1 .* x` from lexing as `1.` `*`.
                if *op == ast::BinaryOp::Pow {
                    self.push("^");
                } else {
                    self.push(" ");
                    self.push(op.symbol());
                    self.push(" ");
                }
                self.expr_at(rhs, right);
            }
            ast::ExprKind::If {
                branches,
                else_value,
            } => {
                // Nested if-expressions are parenthesized except after the
                // final `else`, where `else if` must stay distinct from
                // `elseif` (they lower to different trees).
                for (i, (cond, value)) in branches.iter().enumerate() {
                    self.push(if i == 0 { "if " } else { " elseif " });
                    self.expr_at(cond, Level::Simple);
                    self.push(" then ");
                    self.expr_at(value, Level::Simple);
                }
                self.push(" else ");
                self.expr(else_value);
            }
            ast::ExprKind::Range { start, step, stop } => {
                self.expr_at(start, Level::Or);
                self.push(":");
                if let Some(step) = step {
                    self.expr_at(step, Level::Or);
                    self.push(":");
                }
                self.expr_at(stop, Level::Or);
            }
            ast::ExprKind::Array(elements) => {
                self.push("{");
                self.sep(elements, ", ", Printer::expr);
                self.push("}");
            }
            ast::ExprKind::Comprehension { element, indices } => {
                self.push("{");
                self.expr(element);
                self.push(" for ");
                self.for_indices(indices);
                self.push("}");
            }
            ast::ExprKind::Matrix(rows) => {
                self.push("[");
                self.sep(rows, "; ", |p, row| p.sep(row, ", ", Printer::expr));
                self.push("]");
            }
            ast::ExprKind::Tuple(elements) => self.output_list(elements),
            ast::ExprKind::Subscripted { base, subscripts } => {
                self.parenthesized_base(base);
                self.subscripts(subscripts);
            }
            ast::ExprKind::Member { base, member } => {
                self.parenthesized_base(base);
                self.push(".");
                self.ident(member);
            }
            ast::ExprKind::End => self.push("end"),
            ast::ExprKind::PartialApplication {
                function,
                arguments,
            } => {
                self.push("function ");
                self.name(function);
                self.push("(");
                self.sep(arguments, ", ", Printer::named_argument);
                self.push(")");
            }
        }
    }

    /// A real literal that reads back as the same `f64` and as a Real:
    /// Rust's shortest round-trip form always has a `.` or an exponent
    /// (`5.0`, `1e-5`, `1e20`), which is a valid UNSIGNED-NUMBER.
    fn real(&mut self, x: f64) {
        if x.is_nan() {
            // Never lowered from source; this at least evaluates to NaN.
            self.push("(0.0 / 0.0)");
        } else if x.is_infinite() {
            // A literal too large for f64 (`1e400`) lowers to infinity, and
            // so does this one.
            self.push(if x > 0.0 { "1e999" } else { "(-1e999)" });
        } else if x.is_sign_negative() {
            // Never lowered from source (minus is a unary node).
            self.push(&format!("(-{:?})", -x));
        } else {
            self.push(&format!("{x:?}"));
        }
    }

    /// `(e)` before `[...]` or `.m`; a tuple brings its own parentheses.
    fn parenthesized_base(&mut self, base: &ast::Expr) {
        if let ast::ExprKind::Tuple(elements) = &base.kind {
            self.output_list(elements);
        } else {
            self.push("(");
            self.expr(base);
            self.push(")");
        }
    }

    /// `(a, , b)`: MLS A.2.7 `output-expression-list` in parentheses.
    fn output_list(&mut self, elements: &[Option<ast::Expr>]) {
        self.push("(");
        self.sep(elements, ", ", |p, e| {
            if let Some(e) = e {
                p.expr(e);
            }
        });
        self.push(")");
    }

    fn call_arguments(&mut self, args: &ast::CallArguments) {
        self.push("(");
        self.sep(&args.positional, ", ", Printer::expr);
        if let Some(indices) = &args.iterators {
            self.push(" for ");
            self.for_indices(indices);
        }
        if !args.named.is_empty() {
            if !args.positional.is_empty() {
                self.push(", ");
            }
            self.sep(&args.named, ", ", Printer::named_argument);
        }
        self.push(")");
    }

    fn named_argument(&mut self, arg: &ast::NamedArgument) {
        self.ident(&arg.name);
        self.push(" = ");
        self.expr(&arg.value);
    }

    fn for_indices(&mut self, indices: &[ast::ForIndex]) {
        self.sep(indices, ", ", |p, index| {
            p.ident(&index.name);
            if let Some(range) = &index.range {
                p.push(" in ");
                p.expr(range);
            }
        });
    }

    // ── Modifications ────────────────────────────────────────────────────

    fn class_modification(&mut self, m: &ast::ClassModification) {
        self.push("(");
        self.sep(&m.arguments, ", ", Printer::argument);
        self.push(")");
    }

    /// A modification as it follows a name: `(mods) = v`, ` = v`, ` := v`.
    fn modification(&mut self, m: &ast::Modification) {
        if let Some(cm) = &m.class_modification {
            self.class_modification(cm);
        }
        if let Some(v) = &m.value {
            self.push(if v.assign { " := " } else { " = " });
            match &v.value {
                ast::ModificationExpr::Expr(e) => self.expr(e),
                ast::ModificationExpr::Break { .. } => self.push("break"),
            }
        }
    }

    fn argument(&mut self, arg: &ast::Argument) {
        match arg {
            ast::Argument::Modification(m) => {
                if m.each {
                    self.push("each ");
                }
                if m.is_final {
                    self.push("final ");
                }
                self.name(&m.name);
                if let Some(modification) = &m.modification {
                    self.modification(modification);
                }
                self.description_strings(&m.description);
            }
            ast::Argument::Redeclaration(r) => {
                if r.redeclare {
                    self.push("redeclare ");
                }
                if r.each {
                    self.push("each ");
                }
                if r.is_final {
                    self.push("final ");
                }
                if r.replaceable {
                    self.push("replaceable ");
                }
                match &r.element {
                    ast::RedeclaredElement::Class(class) => self.class_def(class),
                    ast::RedeclaredElement::Component(clause) => self.component_clause(clause),
                }
                if let Some(c) = &r.constraint {
                    self.constraint(c);
                }
            }
            ast::Argument::Break(b) => {
                self.push("break ");
                match b {
                    ast::InheritanceBreak::Element(id) => self.ident(id),
                    ast::InheritanceBreak::Connect { from, to, .. } => {
                        self.connect(from, to);
                    }
                }
            }
        }
    }

    /// ` constrainedby A(mods) "doc"`.
    fn constraint(&mut self, c: &ast::Constraint) {
        self.push(" constrainedby ");
        self.name(&c.base);
        if let Some(m) = &c.modification {
            self.class_modification(m);
        }
        self.description(&c.description);
    }

    // ── Classes ──────────────────────────────────────────────────────────

    fn stored_definition(&mut self, sd: &ast::StoredDefinition) {
        if let Some(within) = &sd.within {
            self.push("within");
            if let Some(name) = &within.name {
                self.push(" ");
                self.name(name);
            }
            self.push(";");
            self.newline();
        }
        for (i, stored) in sd.classes.iter().enumerate() {
            if i > 0 {
                self.newline();
            }
            if stored.is_final {
                self.push("final ");
            }
            self.class_def(&stored.class);
            self.push(";");
            self.newline();
        }
    }

    /// A class definition starting at the current position; a long class
    /// ends with `end A` at the current indentation (no `;`).
    fn class_def(&mut self, c: &ast::ClassDef) {
        if c.encapsulated {
            self.push("encapsulated ");
        }
        if c.partial {
            self.push("partial ");
        }
        match c.purity {
            Some(ast::Purity::Pure) => self.push("pure "),
            Some(ast::Purity::Impure) => self.push("impure "),
            None => {}
        }
        self.push(c.kind.keyword());
        self.push(" ");
        match &c.body {
            ast::ClassBody::Long(long) => {
                if let Some(ext) = &long.extends {
                    self.push("extends ");
                    self.ident(&c.name);
                    if let Some(m) = &ext.modification {
                        self.class_modification(m);
                    }
                } else {
                    self.ident(&c.name);
                }
                self.description_strings(&long.description);
                self.newline();
                self.composition(&long.composition);
                self.write_indent();
                self.push("end ");
                self.ident(&long.end_name);
            }
            ast::ClassBody::Short(short) => {
                self.ident(&c.name);
                self.push(" = ");
                match short.base_prefix {
                    Some(ast::Causality::Input) => self.push("input "),
                    Some(ast::Causality::Output) => self.push("output "),
                    None => {}
                }
                self.name(&short.base);
                if let Some(subs) = &short.subscripts {
                    self.subscripts(subs);
                }
                if let Some(m) = &short.modification {
                    self.class_modification(m);
                }
                self.description(&short.description);
            }
            ast::ClassBody::Enumeration(e) => {
                self.ident(&c.name);
                self.push(" = enumeration(");
                match &e.literals {
                    Some(literals) => self.sep(literals, ", ", |p, lit| {
                        p.ident(&lit.name);
                        p.description(&lit.description);
                    }),
                    None => self.push(":"),
                }
                self.push(")");
                self.description(&e.description);
            }
            ast::ClassBody::Der(d) => {
                self.ident(&c.name);
                self.push(" = der(");
                self.name(&d.function);
                for v in &d.variables {
                    self.push(", ");
                    self.ident(v);
                }
                self.push(")");
                self.description(&d.description);
            }
        }
    }

    /// The body of a long class: elements one level in, section keywords at
    /// the class's own level.
    fn composition(&mut self, c: &ast::Composition) {
        self.indent += 1;
        self.elements(&c.elements);
        self.indent -= 1;
        for section in &c.sections {
            self.write_indent();
            self.indent += 1;
            match section {
                ast::Section::Public { elements, .. } => {
                    self.push("public");
                    self.newline();
                    self.elements(elements);
                }
                ast::Section::Protected { elements, .. } => {
                    self.push("protected");
                    self.newline();
                    self.elements(elements);
                }
                ast::Section::Equation {
                    initial, equations, ..
                } => {
                    self.push(if *initial {
                        "initial equation"
                    } else {
                        "equation"
                    });
                    self.newline();
                    self.equations(equations);
                }
                ast::Section::Algorithm {
                    initial,
                    statements,
                    ..
                } => {
                    self.push(if *initial {
                        "initial algorithm"
                    } else {
                        "algorithm"
                    });
                    self.newline();
                    self.statements(statements);
                }
            }
            self.indent -= 1;
        }
        self.indent += 1;
        if let Some(ext) = &c.external {
            self.write_indent();
            self.external(ext);
            self.push(";");
            self.newline();
        }
        if let Some(a) = &c.annotation {
            self.write_indent();
            self.annotation(a);
            self.push(";");
            self.newline();
        }
        self.indent -= 1;
    }

    fn external(&mut self, ext: &ast::External) {
        self.push("external");
        if let Some(lang) = &ext.language {
            self.push(" ");
            self.string(lang);
        }
        if let Some(call) = &ext.call {
            self.push(" ");
            if let Some(out) = &call.output {
                self.component_ref(out);
                self.push(" = ");
            }
            self.ident(&call.function);
            self.push("(");
            self.sep(&call.arguments, ", ", Printer::expr);
            self.push(")");
        }
        if let Some(a) = &ext.annotation {
            self.push(" ");
            self.annotation(a);
        }
    }

    fn elements(&mut self, elements: &[ast::Element]) {
        for e in elements {
            self.write_indent();
            self.element(e);
            self.push(";");
            self.newline();
        }
    }

    fn element(&mut self, e: &ast::Element) {
        match e {
            ast::Element::Import(import) => {
                self.push("import ");
                match &import.kind {
                    ast::ImportKind::Qualified(name) => self.name(name),
                    ast::ImportKind::Renaming { alias, name } => {
                        self.ident(alias);
                        self.push(" = ");
                        self.name(name);
                    }
                    ast::ImportKind::Unqualified(name) => {
                        self.name(name);
                        self.push(".*");
                    }
                    ast::ImportKind::Multiple { name, imports } => {
                        self.name(name);
                        self.push(".{");
                        self.sep(imports, ", ", Printer::ident);
                        self.push("}");
                    }
                }
                self.description(&import.description);
            }
            ast::Element::Extends(ext) => {
                self.push("extends ");
                self.name(&ext.base);
                if let Some(m) = &ext.modification {
                    self.class_modification(m);
                }
                if let Some(a) = &ext.annotation {
                    self.push(" ");
                    self.annotation(a);
                }
            }
            ast::Element::Class(class) => {
                self.element_prefixes(&class.prefixes);
                self.class_def(&class.class);
                if let Some(c) = &class.constraint {
                    self.constraint(c);
                }
            }
            ast::Element::Component(component) => {
                self.element_prefixes(&component.prefixes);
                self.component_clause(&component.clause);
                if let Some(c) = &component.constraint {
                    self.constraint(c);
                }
            }
        }
    }

    fn element_prefixes(&mut self, p: &ast::ElementPrefixes) {
        for (set, keyword) in [
            (p.redeclare, "redeclare "),
            (p.is_final, "final "),
            (p.inner, "inner "),
            (p.outer, "outer "),
            (p.replaceable, "replaceable "),
        ] {
            if set {
                self.push(keyword);
            }
        }
    }

    fn component_clause(&mut self, c: &ast::ComponentClause) {
        match c.prefix.connector {
            Some(ast::ConnectorPrefix::Flow) => self.push("flow "),
            Some(ast::ConnectorPrefix::Stream) => self.push("stream "),
            None => {}
        }
        match c.prefix.variability {
            Some(ast::Variability::Discrete) => self.push("discrete "),
            Some(ast::Variability::Parameter) => self.push("parameter "),
            Some(ast::Variability::Constant) => self.push("constant "),
            None => {}
        }
        match c.prefix.causality {
            Some(ast::Causality::Input) => self.push("input "),
            Some(ast::Causality::Output) => self.push("output "),
            None => {}
        }
        self.name(&c.type_name);
        if let Some(subs) = &c.subscripts {
            self.subscripts(subs);
        }
        self.push(" ");
        self.sep(&c.components, ", ", |p, d| {
            p.ident(&d.name);
            if let Some(subs) = &d.subscripts {
                p.subscripts(subs);
            }
            if let Some(m) = &d.modification {
                p.modification(m);
            }
            if let Some(cond) = &d.condition {
                p.push(" if ");
                p.expr(cond);
            }
            p.description(&d.description);
        });
    }

    // ── Equations and statements ─────────────────────────────────────────

    fn equations(&mut self, equations: &[ast::Equation]) {
        for eq in equations {
            self.write_indent();
            self.equation(eq);
            self.push(";");
            self.newline();
        }
    }

    /// One equation from the current position; nested lines are indented
    /// and the closing `end if` etc. sits at the current indentation.
    fn equation(&mut self, eq: &ast::Equation) {
        match &eq.kind {
            ast::EquationKind::Simple { lhs, rhs } => {
                self.expr_at(lhs, Level::Simple);
                self.push(" = ");
                self.expr(rhs);
            }
            ast::EquationKind::If {
                branches,
                else_branch,
            } => {
                for (i, b) in branches.iter().enumerate() {
                    if i > 0 {
                        self.write_indent();
                        self.push("else");
                    }
                    self.push("if ");
                    self.expr(&b.condition);
                    self.push(" then");
                    self.block(|p| p.equations(&b.body));
                }
                if let Some(body) = else_branch {
                    self.write_indent();
                    self.push("else");
                    self.block(|p| p.equations(body));
                }
                self.write_indent();
                self.push("end if");
            }
            ast::EquationKind::For { indices, body } => {
                self.push("for ");
                self.for_indices(indices);
                self.push(" loop");
                self.block(|p| p.equations(body));
                self.write_indent();
                self.push("end for");
            }
            ast::EquationKind::Connect { from, to } => self.connect(from, to),
            ast::EquationKind::When { branches } => {
                for (i, b) in branches.iter().enumerate() {
                    if i > 0 {
                        self.write_indent();
                        self.push("else");
                    }
                    self.push("when ");
                    self.expr(&b.condition);
                    self.push(" then");
                    self.block(|p| p.equations(&b.body));
                }
                self.write_indent();
                self.push("end when");
            }
            ast::EquationKind::Call {
                function,
                arguments,
            } => {
                self.component_ref(function);
                self.call_arguments(arguments);
            }
        }
        self.description(&eq.description);
    }

    fn connect(&mut self, from: &ast::ComponentRef, to: &ast::ComponentRef) {
        self.push("connect(");
        self.component_ref(from);
        self.push(", ");
        self.component_ref(to);
        self.push(")");
    }

    /// Ends the current line and writes `body` one level deeper.
    fn block(&mut self, body: impl FnOnce(&mut Printer)) {
        self.newline();
        self.indent += 1;
        body(self);
        self.indent -= 1;
    }

    fn statements(&mut self, statements: &[ast::Statement]) {
        for s in statements {
            self.write_indent();
            self.statement(s);
            self.push(";");
            self.newline();
        }
    }

    fn statement(&mut self, s: &ast::Statement) {
        match &s.kind {
            ast::StatementKind::Assignment { target, value } => {
                self.component_ref(target);
                self.push(" := ");
                self.expr(value);
            }
            ast::StatementKind::Call {
                function,
                arguments,
            } => {
                self.component_ref(function);
                self.call_arguments(arguments);
            }
            ast::StatementKind::MultiAssignment {
                targets,
                function,
                arguments,
            } => {
                self.output_list(targets);
                self.push(" := ");
                self.component_ref(function);
                self.call_arguments(arguments);
            }
            ast::StatementKind::Break => self.push("break"),
            ast::StatementKind::Return => self.push("return"),
            ast::StatementKind::If {
                branches,
                else_branch,
            } => {
                for (i, b) in branches.iter().enumerate() {
                    if i > 0 {
                        self.write_indent();
                        self.push("else");
                    }
                    self.push("if ");
                    self.expr(&b.condition);
                    self.push(" then");
                    self.block(|p| p.statements(&b.body));
                }
                if let Some(body) = else_branch {
                    self.write_indent();
                    self.push("else");
                    self.block(|p| p.statements(body));
                }
                self.write_indent();
                self.push("end if");
            }
            ast::StatementKind::For { indices, body } => {
                self.push("for ");
                self.for_indices(indices);
                self.push(" loop");
                self.block(|p| p.statements(body));
                self.write_indent();
                self.push("end for");
            }
            ast::StatementKind::While { condition, body } => {
                self.push("while ");
                self.expr(condition);
                self.push(" loop");
                self.block(|p| p.statements(body));
                self.write_indent();
                self.push("end while");
            }
            ast::StatementKind::When { branches } => {
                for (i, b) in branches.iter().enumerate() {
                    if i > 0 {
                        self.write_indent();
                        self.push("else");
                    }
                    self.push("when ");
                    self.expr(&b.condition);
                    self.push(" then");
                    self.block(|p| p.statements(&b.body));
                }
                self.write_indent();
                self.push("end when");
            }
        }
        self.description(&s.description);
    }
}

/// Implements `Display` through one printer method.
macro_rules! display {
    ($($ty:ty => $method:ident),* $(,)?) => {$(
        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                let mut p = Printer::default();
                p.$method(self);
                f.write_str(&p.finish())
            }
        }
    )*};
}

display! {
    // The whole file, each class followed by `;` and a newline.
    ast::StoredDefinition => stored_definition,
    // Without the trailing `;`, as for the other elements and equations.
    ast::ClassDef => class_def,
    ast::Element => element,
    ast::Equation => equation,
    ast::Statement => statement,
    ast::Expr => expr,
    ast::ClassModification => class_modification,
    ast::Argument => argument,
    ast::Annotation => annotation,
    ast::ComponentClause => component_clause,
    ast::ComponentRef => component_ref,
    ast::Name => name,
    ast::Ident => ident,
    ast::StringLit => string,
}

/// Prints the text that follows a name, without a leading space:
/// `(start = 1) = 2`, `= 2` or `:= 2`.
impl fmt::Display for ast::Modification {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut p = Printer::default();
        p.modification(self);
        f.write_str(p.finish().trim_start())
    }
}

#[cfg(test)]
mod tests {
    use crate::ast::{self, BinaryOp, ExprKind, UnaryOp};
    use causa_base::{FileId, Span};

    fn sp() -> Span {
        Span::new(FileId(0), 0..0)
    }

    fn id(name: &str) -> ast::Ident {
        ast::Ident {
            name: name.to_string(),
            span: sp(),
        }
    }

    fn name(dotted: &str) -> ast::Name {
        ast::Name {
            global: false,
            parts: dotted.split('.').map(id).collect(),
            span: sp(),
        }
    }

    fn cref(dotted: &str) -> ast::ComponentRef {
        ast::ComponentRef {
            global: false,
            parts: dotted
                .split('.')
                .map(|n| ast::RefPart {
                    name: id(n),
                    subscripts: None,
                })
                .collect(),
            span: sp(),
        }
    }

    fn e(kind: ExprKind) -> ast::Expr {
        ast::Expr { kind, span: sp() }
    }

    fn v(dotted: &str) -> ast::Expr {
        e(ExprKind::Ref(cref(dotted)))
    }

    fn int(n: u64) -> ast::Expr {
        e(ExprKind::Integer(n))
    }

    fn real(x: f64) -> ast::Expr {
        e(ExprKind::Real(x))
    }

    fn bin(op: BinaryOp, lhs: ast::Expr, rhs: ast::Expr) -> ast::Expr {
        e(ExprKind::Binary {
            op,
            lhs: Box::new(lhs),
            rhs: Box::new(rhs),
        })
    }

    fn un(op: UnaryOp, operand: ast::Expr) -> ast::Expr {
        e(ExprKind::Unary {
            op,
            operand: Box::new(operand),
        })
    }

    fn if_expr(cond: ast::Expr, then: ast::Expr, else_value: ast::Expr) -> ast::Expr {
        e(ExprKind::If {
            branches: vec![(cond, then)],
            else_value: Box::new(else_value),
        })
    }

    fn range(start: ast::Expr, step: Option<ast::Expr>, stop: ast::Expr) -> ast::Expr {
        e(ExprKind::Range {
            start: Box::new(start),
            step: step.map(Box::new),
            stop: Box::new(stop),
        })
    }

    fn call(f: &str, positional: Vec<ast::Expr>) -> ast::Expr {
        e(ExprKind::Call {
            function: ast::CallTarget::Ref(cref(f)),
            arguments: ast::CallArguments {
                positional,
                ..Default::default()
            },
        })
    }

    fn for_index(n: &str, r: Option<ast::Expr>) -> ast::ForIndex {
        ast::ForIndex {
            name: id(n),
            range: r,
            span: sp(),
        }
    }

    fn s(raw: &str) -> ast::StringLit {
        ast::StringLit {
            raw: raw.to_string(),
            span: sp(),
        }
    }

    fn emod(n: &str, value: ast::Expr) -> ast::Argument {
        ast::Argument::Modification(ast::ElementModification {
            each: false,
            is_final: false,
            name: name(n),
            modification: Some(value_mod(value)),
            description: vec![],
            span: sp(),
        })
    }

    fn value_mod(value: ast::Expr) -> ast::Modification {
        ast::Modification {
            class_modification: None,
            value: Some(ast::ModificationValue {
                assign: false,
                value: ast::ModificationExpr::Expr(value),
            }),
            span: sp(),
        }
    }

    fn cmod(arguments: Vec<ast::Argument>) -> ast::ClassModification {
        ast::ClassModification {
            arguments,
            span: sp(),
        }
    }

    fn component(
        prefix: ast::TypePrefix,
        ty: &str,
        decl: &str,
        modification: Option<ast::Modification>,
    ) -> ast::ComponentClause {
        ast::ComponentClause {
            prefix,
            type_name: name(ty),
            subscripts: None,
            components: vec![ast::ComponentDecl {
                name: id(decl),
                subscripts: None,
                modification,
                condition: None,
                description: ast::Description::default(),
                span: sp(),
            }],
            span: sp(),
        }
    }

    fn eq(kind: ast::EquationKind) -> ast::Equation {
        ast::Equation {
            kind,
            description: ast::Description::default(),
            span: sp(),
        }
    }

    fn st(kind: ast::StatementKind) -> ast::Statement {
        ast::Statement {
            kind,
            description: ast::Description::default(),
            span: sp(),
        }
    }

    fn check(expr: ast::Expr, expected: &str) {
        assert_eq!(expr.to_string(), expected);
    }

    #[test]
    fn unary_minus_and_products() {
        use BinaryOp::*;
        use UnaryOp::Minus;
        check(un(Minus, bin(Mul, v("a"), v("b"))), "-a * b");
        check(bin(Mul, un(Minus, v("a")), v("b")), "(-a) * b");
        check(bin(Mul, v("a"), un(Minus, v("b"))), "a * (-b)");
        check(bin(Add, un(Minus, v("a")), v("b")), "-a + b");
        check(bin(Add, v("a"), un(Minus, v("b"))), "a + (-b)");
        check(un(Minus, bin(Add, v("a"), v("b"))), "-(a + b)");
        check(un(Minus, un(Minus, v("a"))), "-(-a)");
        check(bin(Lt, un(Minus, v("a")), v("b")), "-a < b");
        check(un(UnaryOp::ElemMinus, v("a")), ".-a");
    }

    #[test]
    fn associativity() {
        use BinaryOp::*;
        check(bin(Mul, bin(Add, v("a"), v("b")), v("c")), "(a + b) * c");
        check(bin(Sub, bin(Sub, v("a"), v("b")), v("c")), "a - b - c");
        check(bin(Sub, v("a"), bin(Sub, v("b"), v("c"))), "a - (b - c)");
        check(bin(Add, v("a"), bin(Mul, v("b"), v("c"))), "a + b * c");
        check(bin(Div, v("a"), bin(Mul, v("b"), v("c"))), "a / (b * c)");
        check(bin(Div, bin(Mul, v("a"), v("b")), v("c")), "a * b / c");
        check(bin(Or, v("a"), bin(Or, v("b"), v("c"))), "a or (b or c)");
        check(bin(Or, bin(And, v("a"), v("b")), v("c")), "a and b or c");
        check(bin(And, v("a"), bin(Or, v("b"), v("c"))), "a and (b or c)");
        check(bin(ElemMul, int(1), v("x")), "1 .* x");
    }

    #[test]
    fn power() {
        use BinaryOp::*;
        check(bin(Pow, un(UnaryOp::Minus, v("a")), int(2)), "(-a)^2");
        check(un(UnaryOp::Minus, bin(Pow, v("a"), int(2))), "-a^2");
        check(bin(Pow, v("a"), bin(Pow, v("b"), v("c"))), "a^(b^c)");
        check(bin(Pow, bin(Pow, v("a"), v("b")), v("c")), "(a^b)^c");
        check(bin(Mul, bin(Pow, v("a"), int(2)), v("b")), "a^2 * b");
        check(bin(Pow, bin(Mul, v("a"), v("b")), int(2)), "(a * b)^2");
        check(bin(ElemPow, v("a"), int(2)), "a .^ 2");
    }

    #[test]
    fn relations_and_logic() {
        use BinaryOp::*;
        check(bin(Eq, bin(Lt, v("a"), v("b")), v("c")), "(a < b) == c");
        check(bin(Lt, v("a"), bin(Add, v("b"), int(1))), "a < b + 1");
        check(un(UnaryOp::Not, bin(And, v("a"), v("b"))), "not (a and b)");
        check(un(UnaryOp::Not, bin(Lt, v("a"), v("b"))), "not a < b");
        check(un(UnaryOp::Not, un(UnaryOp::Not, v("a"))), "not (not a)");
        check(bin(And, un(UnaryOp::Not, v("a")), v("b")), "not a and b");
        check(bin(Lt, un(UnaryOp::Not, v("a")), v("b")), "(not a) < b");
        check(un(UnaryOp::Not, un(UnaryOp::Minus, v("a"))), "not -a");
    }

    #[test]
    fn if_and_range_operands() {
        use BinaryOp::*;
        let ife = || if_expr(v("c"), int(1), int(2));
        check(bin(Add, v("a"), ife()), "a + (if c then 1 else 2)");
        check(ife(), "if c then 1 else 2");
        check(
            if_expr(v("c"), int(1), if_expr(v("d"), int(2), int(3))),
            "if c then 1 else if d then 2 else 3",
        );
        check(
            e(ExprKind::If {
                branches: vec![(v("c"), int(1)), (v("d"), int(2))],
                else_value: Box::new(int(3)),
            }),
            "if c then 1 elseif d then 2 else 3",
        );
        check(
            if_expr(ife(), ife(), int(3)),
            "if (if c then 1 else 2) then (if c then 1 else 2) else 3",
        );
        let r = range(int(1), None, int(3));
        check(r.clone(), "1:3");
        check(range(int(1), Some(int(2)), v("n")), "1:2:n");
        check(call("f", vec![r.clone()]), "f(1:3)");
        check(bin(Mul, r.clone(), int(2)), "(1:3) * 2");
        check(range(r, None, int(4)), "(1:3):4");
        check(
            range(un(UnaryOp::Minus, int(1)), None, bin(Add, v("n"), int(1))),
            "-1:n + 1",
        );
        check(range(bin(Or, v("a"), v("b")), None, v("c")), "a or b:c");
    }

    #[test]
    fn parenthesized_bases() {
        let sub = |base: ast::Expr| {
            e(ExprKind::Subscripted {
                base: Box::new(base),
                subscripts: vec![ast::Subscript::Expr(int(1))],
            })
        };
        // A plain reference as base must keep its parentheses: `a[1]` would
        // lower to a subscripted component reference instead.
        check(sub(v("a")), "(a)[1]");
        check(sub(call("f", vec![v("x")])), "(f(x))[1]");
        check(sub(sub(v("a"))), "((a)[1])[1]");
        let tuple = e(ExprKind::Tuple(vec![Some(v("a")), None, Some(v("b"))]));
        check(tuple.clone(), "(a, , b)");
        check(sub(tuple), "(a, , b)[1]");
        check(
            e(ExprKind::Member {
                base: Box::new(call("f", vec![])),
                member: id("m"),
            }),
            "(f()).m",
        );
        check(bin(BinaryOp::Pow, sub(v("a")), int(2)), "(a)[1]^2");
    }

    #[test]
    fn literals() {
        check(real(5.0), "5.0");
        check(real(0.5), "0.5");
        check(real(1e-5), "1e-5");
        check(real(1e20), "1e20");
        check(real(123456.789), "123456.789");
        check(real(f64::INFINITY), "1e999");
        check(int(42), "42");
        check(e(ExprKind::Bool(true)), "true");
        check(e(ExprKind::String(s(r#"a\"b\n"#))), r#""a\"b\n""#);
        check(e(ExprKind::End), "end");
        check(bin(BinaryOp::Sub, v("x"), real(-2.0)), "x - (-2.0)");
    }

    #[test]
    fn calls_and_arrays() {
        let mut args = ast::CallArguments {
            positional: vec![v("a"), v("b")],
            named: vec![ast::NamedArgument {
                name: id("c"),
                value: int(2),
                span: sp(),
            }],
            iterators: None,
            span: None,
        };
        let f = |args: ast::CallArguments| {
            e(ExprKind::Call {
                function: ast::CallTarget::Ref(cref("f")),
                arguments: args,
            })
        };
        check(f(args.clone()), "f(a, b, c = 2)");
        args.positional.clear();
        check(f(args), "f(c = 2)");
        let x_i = e(ExprKind::Ref(ast::ComponentRef {
            global: false,
            parts: vec![ast::RefPart {
                name: id("x"),
                subscripts: Some(vec![
                    ast::Subscript::Expr(v("i")),
                    ast::Subscript::Colon { span: sp() },
                ]),
            }],
            span: sp(),
        }));
        check(x_i.clone(), "x[i, :]");
        let reduction = e(ExprKind::Call {
            function: ast::CallTarget::Ref(cref("sum")),
            arguments: ast::CallArguments {
                positional: vec![x_i.clone()],
                named: vec![],
                iterators: Some(vec![
                    for_index("i", Some(range(int(1), None, v("n")))),
                    for_index("j", None),
                ]),
                span: None,
            },
        });
        check(reduction, "sum(x[i, :] for i in 1:n, j)");
        check(
            e(ExprKind::Call {
                function: ast::CallTarget::Builtin(id("der")),
                arguments: ast::CallArguments {
                    positional: vec![v("x")],
                    ..Default::default()
                },
            }),
            "der(x)",
        );
        check(
            call(
                "g",
                vec![e(ExprKind::PartialApplication {
                    function: name("F"),
                    arguments: vec![ast::NamedArgument {
                        name: id("a"),
                        value: int(1),
                        span: sp(),
                    }],
                })],
            ),
            "g(function F(a = 1))",
        );
        check(e(ExprKind::Array(vec![int(1), int(2)])), "{1, 2}");
        check(
            e(ExprKind::Comprehension {
                element: Box::new(x_i),
                indices: vec![for_index("i", Some(v("r")))],
            }),
            "{x[i, :] for i in r}",
        );
        check(
            e(ExprKind::Matrix(vec![
                vec![v("a"), v("b")],
                vec![v("c"), v("d")],
            ])),
            "[a, b; c, d]",
        );
        let mut global = cref("Modelica.Constants.pi");
        global.global = true;
        check(e(ExprKind::Ref(global)), ".Modelica.Constants.pi");
    }

    #[test]
    fn modifications() {
        let m = ast::Modification {
            class_modification: Some(cmod(vec![
                emod("start", int(1)),
                ast::Argument::Modification(ast::ElementModification {
                    each: true,
                    is_final: true,
                    name: name("a.b"),
                    modification: None,
                    description: vec![s("x"), s("y")],
                    span: sp(),
                }),
            ])),
            value: Some(ast::ModificationValue {
                assign: false,
                value: ast::ModificationExpr::Break { span: sp() },
            }),
            span: sp(),
        };
        assert_eq!(
            m.to_string(),
            r#"(start = 1, each final a.b "x" + "y") = break"#
        );
        assert_eq!(value_mod(int(3)).to_string(), "= 3");

        let redeclare = ast::Argument::Redeclaration(ast::ElementRedeclaration {
            redeclare: true,
            each: true,
            is_final: false,
            replaceable: true,
            element: ast::RedeclaredElement::Component(component(
                ast::TypePrefix {
                    variability: Some(ast::Variability::Parameter),
                    ..Default::default()
                },
                "Real",
                "x",
                Some(value_mod(int(1))),
            )),
            constraint: Some(ast::Constraint {
                base: name("Real"),
                modification: None,
                description: ast::Description::default(),
                span: sp(),
            }),
            span: sp(),
        });
        assert_eq!(
            redeclare.to_string(),
            "redeclare each replaceable parameter Real x = 1 constrainedby Real"
        );

        let short = ast::ClassDef {
            encapsulated: false,
            partial: false,
            purity: None,
            kind: ast::ClassKind::Package,
            name: id("Medium"),
            body: ast::ClassBody::Short(Box::new(ast::ShortClass {
                base_prefix: None,
                base: name("M.Water"),
                subscripts: None,
                modification: None,
                description: ast::Description::default(),
            })),
            span: sp(),
        };
        let redeclare_class = ast::Argument::Redeclaration(ast::ElementRedeclaration {
            redeclare: true,
            each: false,
            is_final: false,
            replaceable: false,
            element: ast::RedeclaredElement::Class(Box::new(short)),
            constraint: None,
            span: sp(),
        });
        assert_eq!(
            redeclare_class.to_string(),
            "redeclare package Medium = M.Water"
        );

        let breaks = cmod(vec![
            ast::Argument::Break(ast::InheritanceBreak::Element(id("x"))),
            ast::Argument::Break(ast::InheritanceBreak::Connect {
                from: cref("a.p"),
                to: cref("b"),
                span: sp(),
            }),
        ]);
        assert_eq!(breaks.to_string(), "(break x, break connect(a.p, b))");
    }

    #[test]
    fn component_elements() {
        let mut clause = component(
            ast::TypePrefix {
                connector: Some(ast::ConnectorPrefix::Flow),
                variability: Some(ast::Variability::Discrete),
                causality: Some(ast::Causality::Input),
            },
            "Real",
            "x",
            Some(ast::Modification {
                class_modification: Some(cmod(vec![emod("start", int(1))])),
                value: Some(ast::ModificationValue {
                    assign: false,
                    value: ast::ModificationExpr::Expr(int(3)),
                }),
                span: sp(),
            }),
        );
        clause.subscripts = Some(vec![ast::Subscript::Expr(int(3))]);
        let decl = &mut clause.components[0];
        decl.subscripts = Some(vec![ast::Subscript::Expr(int(2))]);
        decl.condition = Some(v("cond"));
        decl.description = ast::Description {
            strings: vec![s("doc")],
            annotation: Some(ast::Annotation {
                modification: cmod(vec![emod("Evaluate", e(ExprKind::Bool(true)))]),
                span: sp(),
            }),
        };
        let element = ast::Element::Component(ast::ComponentElement {
            prefixes: ast::ElementPrefixes {
                redeclare: true,
                is_final: true,
                inner: true,
                outer: true,
                replaceable: true,
            },
            clause,
            constraint: Some(ast::Constraint {
                base: name("A"),
                modification: Some(cmod(vec![])),
                description: ast::Description {
                    strings: vec![s("c")],
                    annotation: None,
                },
                span: sp(),
            }),
            span: sp(),
        });
        assert_eq!(
            element.to_string(),
            "redeclare final inner outer replaceable flow discrete input Real[3] \
             x[2](start = 1) = 3 if cond \"doc\" annotation(Evaluate = true) \
             constrainedby A() \"c\""
        );

        let import = |kind| {
            ast::Element::Import(ast::Import {
                kind,
                description: ast::Description::default(),
                span: sp(),
            })
        };
        assert_eq!(
            import(ast::ImportKind::Qualified(name("A.B"))).to_string(),
            "import A.B"
        );
        assert_eq!(
            import(ast::ImportKind::Renaming {
                alias: id("D"),
                name: name("A.B")
            })
            .to_string(),
            "import D = A.B"
        );
        assert_eq!(
            import(ast::ImportKind::Unqualified(name("A.B"))).to_string(),
            "import A.B.*"
        );
        assert_eq!(
            import(ast::ImportKind::Multiple {
                name: name("A.B"),
                imports: vec![id("C"), id("D")]
            })
            .to_string(),
            "import A.B.{C, D}"
        );
    }

    #[test]
    fn equations_and_statements() {
        let body = vec![eq(ast::EquationKind::Simple {
            lhs: v("x"),
            rhs: int(1),
        })];
        let if_eq = eq(ast::EquationKind::If {
            branches: vec![
                ast::EquationBranch {
                    condition: v("a"),
                    body: body.clone(),
                },
                ast::EquationBranch {
                    condition: v("b"),
                    body: vec![],
                },
            ],
            else_branch: Some(vec![eq(ast::EquationKind::Connect {
                from: cref("p"),
                to: cref("n"),
            })]),
        });
        assert_eq!(
            if_eq.to_string(),
            "if a then\n  x = 1;\nelseif b then\nelse\n  connect(p, n);\nend if"
        );
        let mut for_eq = eq(ast::EquationKind::For {
            indices: vec![
                for_index("i", Some(range(int(1), None, v("n")))),
                for_index("j", None),
            ],
            body: vec![eq(ast::EquationKind::When {
                branches: vec![
                    ast::EquationBranch {
                        condition: v("c"),
                        body: body.clone(),
                    },
                    ast::EquationBranch {
                        condition: v("d"),
                        body: body.clone(),
                    },
                ],
            })],
        });
        for_eq.description.strings.push(s("loop"));
        assert_eq!(
            for_eq.to_string(),
            "for i in 1:n, j loop\n  when c then\n    x = 1;\n  elsewhen d then\n    \
             x = 1;\n  end when;\nend for \"loop\""
        );
        let lhs_if = eq(ast::EquationKind::Simple {
            lhs: if_expr(v("c"), v("a"), v("b")),
            rhs: if_expr(v("c"), int(1), int(2)),
        });
        assert_eq!(
            lhs_if.to_string(),
            "(if c then a else b) = if c then 1 else 2"
        );

        let multi = st(ast::StatementKind::MultiAssignment {
            targets: vec![Some(v("a")), None, Some(v("b"))],
            function: cref("f"),
            arguments: ast::CallArguments {
                positional: vec![v("x")],
                ..Default::default()
            },
        });
        assert_eq!(multi.to_string(), "(a, , b) := f(x)");
        let while_st = st(ast::StatementKind::While {
            condition: bin(BinaryOp::Lt, v("i"), v("n")),
            body: vec![
                st(ast::StatementKind::Assignment {
                    target: cref("i"),
                    value: bin(BinaryOp::Add, v("i"), int(1)),
                }),
                st(ast::StatementKind::Break),
                st(ast::StatementKind::Return),
            ],
        });
        assert_eq!(
            while_st.to_string(),
            "while i < n loop\n  i := i + 1;\n  break;\n  return;\nend while"
        );
    }

    #[test]
    fn classes_and_files() {
        let inner = ast::ClassDef {
            encapsulated: false,
            partial: false,
            purity: None,
            kind: ast::ClassKind::Type,
            name: id("E"),
            body: ast::ClassBody::Enumeration(Box::new(ast::EnumerationClass {
                literals: Some(vec![
                    ast::EnumLiteral {
                        name: id("a"),
                        description: ast::Description {
                            strings: vec![s("doc")],
                            annotation: None,
                        },
                        span: sp(),
                    },
                    ast::EnumLiteral {
                        name: id("b"),
                        description: ast::Description::default(),
                        span: sp(),
                    },
                ]),
                description: ast::Description::default(),
            })),
            span: sp(),
        };
        let function = ast::ClassDef {
            encapsulated: true,
            partial: false,
            purity: Some(ast::Purity::Impure),
            kind: ast::ClassKind::Function,
            name: id("f"),
            body: ast::ClassBody::Long(Box::new(ast::LongClass {
                extends: None,
                description: vec![],
                composition: ast::Composition {
                    elements: vec![],
                    sections: vec![ast::Section::Algorithm {
                        initial: false,
                        statements: vec![],
                        span: sp(),
                    }],
                    external: Some(ast::External {
                        language: Some(s("C")),
                        call: Some(ast::ExternalCall {
                            output: Some(cref("y")),
                            function: id("g"),
                            arguments: vec![v("x")],
                            span: sp(),
                        }),
                        annotation: None,
                        span: sp(),
                    }),
                    annotation: None,
                },
                end_name: id("f"),
            })),
            span: sp(),
        };
        let model = ast::ClassDef {
            encapsulated: false,
            partial: true,
            purity: None,
            kind: ast::ClassKind::Model,
            name: id("M"),
            body: ast::ClassBody::Long(Box::new(ast::LongClass {
                extends: Some(ast::ExtendsSpecifier {
                    modification: Some(cmod(vec![emod("k", int(1))])),
                }),
                description: vec![s("A model")],
                composition: ast::Composition {
                    elements: vec![
                        ast::Element::Extends(ast::Extends {
                            base: name("Base"),
                            modification: None,
                            annotation: None,
                            span: sp(),
                        }),
                        ast::Element::Class(ast::ClassElement {
                            prefixes: ast::ElementPrefixes::default(),
                            class: Box::new(inner),
                            constraint: None,
                            span: sp(),
                        }),
                    ],
                    sections: vec![
                        ast::Section::Protected {
                            elements: vec![ast::Element::Class(ast::ClassElement {
                                prefixes: ast::ElementPrefixes::default(),
                                class: Box::new(function),
                                constraint: None,
                                span: sp(),
                            })],
                            span: sp(),
                        },
                        ast::Section::Equation {
                            initial: true,
                            equations: vec![eq(ast::EquationKind::Simple {
                                lhs: v("x"),
                                rhs: int(0),
                            })],
                            span: sp(),
                        },
                    ],
                    external: None,
                    annotation: Some(ast::Annotation {
                        modification: cmod(vec![]),
                        span: sp(),
                    }),
                },
                end_name: id("M"),
            })),
            span: sp(),
        };
        let file = ast::StoredDefinition {
            within: Some(ast::Within {
                name: Some(name("A.B")),
                span: sp(),
            }),
            classes: vec![ast::StoredClass {
                is_final: true,
                class: model,
            }],
            span: sp(),
        };
        assert_eq!(
            file.to_string(),
            "within A.B;\n\
             final partial model extends M(k = 1) \"A model\"\n\
             \x20 extends Base;\n\
             \x20 type E = enumeration(a \"doc\", b);\n\
             protected\n\
             \x20 encapsulated impure function f\n\
             \x20 algorithm\n\
             \x20   external \"C\" y = g(x);\n\
             \x20 end f;\n\
             initial equation\n\
             \x20 x = 0;\n\
             \x20 annotation();\n\
             end M;\n"
        );
    }
}
