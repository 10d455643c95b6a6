//! Where equations and statements may be written (MLS 8.3.5, 8.3.6,
//! 8.6, 9.4, 11.2, 12.2): nested `when`, `when` in initial sections,
//! `reinit` outside `when` or of a non-state, `connect` and
//! `Connections.*` inside `when`, `break` outside loops, `return` outside
//! functions, assignments to inputs of a function.

use crate::Ctx;
use crate::eval::Scope;
use crate::lookup::{ClassBody, Found, InstRef, Prim};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::ast;

/// Where a construct is written.
#[derive(Clone, Copy, Default)]
struct Place {
    when: bool,
    initial: bool,
    function: bool,
    in_loop: bool,
    /// Inside `if`, `for`, `while` or `when`.
    nested: bool,
}

fn dotted(r: &ast::ComponentRef) -> String {
    r.parts
        .iter()
        .map(|p| p.name.name.as_str())
        .collect::<Vec<_>>()
        .join(".")
}

/// `assert(false, msg)` or `assert(false, msg, AssertionLevel.error)`.
fn always_fails(arguments: &ast::CallArguments) -> bool {
    let literal_false = matches!(
        arguments.positional.first().map(|e| &e.kind),
        Some(ast::ExprKind::Bool(false))
    );
    let level = arguments.positional.get(2).or_else(|| {
        arguments
            .named
            .iter()
            .find(|a| a.name.name == "level")
            .map(|a| &a.value)
    });
    let error_level = match level {
        None => true,
        Some(e) => matches!(&e.kind, ast::ExprKind::Ref(r) if dotted(r) == "AssertionLevel.error"),
    };
    literal_false && error_level
}

impl<'a> Ctx<'a> {
    /// Checks an equation or algorithm section of `scope` once.
    pub(crate) fn check_section(
        &mut self,
        scope: &InstRef<'a>,
        section: &'a ast::Section,
        function: bool,
    ) {
        if !self.checked.first_section(section) {
            return;
        }
        let sc = Scope::new(scope);
        match section {
            ast::Section::Equation {
                initial, equations, ..
            } => {
                let place = Place {
                    initial: *initial,
                    function,
                    ..Place::default()
                };
                for e in equations {
                    self.check_equation(e, place, &sc);
                }
            }
            ast::Section::Algorithm {
                initial,
                statements,
                ..
            } => {
                let place = Place {
                    initial: *initial,
                    function,
                    ..Place::default()
                };
                for s in statements {
                    self.check_statement(s, place, &sc);
                }
            }
            _ => {}
        }
    }

    fn section_error(&mut self, message: String, span: Span) {
        self.diags
            .push(Diagnostic::error(codes::EF003, message, span));
    }

    fn check_when_place(&mut self, place: Place, span: Span) {
        if place.when {
            self.section_error(
                "`when` cannot be nested in another `when` (MLS 8.3.5)".into(),
                span,
            );
        } else if place.initial {
            self.section_error(
                "`when` is not allowed in an initial section (MLS 8.6)".into(),
                span,
            );
        } else if place.function {
            self.section_error(
                "`when` is not allowed in a function (MLS 12.2)".into(),
                span,
            );
        }
    }

    fn check_equation(&mut self, e: &'a ast::Equation, place: Place, sc: &Scope<'a>) {
        use ast::EquationKind as K;
        match &e.kind {
            K::Simple { lhs, .. } => {
                // Inside `when` an equation defines its left-hand side:
                // a component reference or a tuple of them (MLS 8.3.5.1).
                let defines = matches!(&lhs.kind, ast::ExprKind::Ref(_) | ast::ExprKind::Tuple(_));
                if place.when && !defines {
                    self.section_error(
                        "an equation inside `when` must have a variable on its left-hand side (MLS 8.3.5.1)"
                            .into(),
                        lhs.span,
                    );
                }
            }
            K::Connect { .. } => {
                if place.when {
                    self.section_error(
                        "`connect` is not allowed inside `when` (MLS 9.3)".into(),
                        e.span,
                    );
                }
            }
            K::If {
                branches,
                else_branch,
            } => {
                let place = Place {
                    nested: true,
                    ..place
                };
                for b in branches {
                    for x in &b.body {
                        self.check_equation(x, place, sc);
                    }
                }
                for x in else_branch.iter().flatten() {
                    self.check_equation(x, place, sc);
                }
            }
            K::For { body, .. } => {
                let place = Place {
                    nested: true,
                    ..place
                };
                for x in body {
                    self.check_equation(x, place, sc);
                }
            }
            K::When { branches } => {
                self.check_when_place(place, e.span);
                let inner = Place {
                    when: true,
                    nested: true,
                    ..place
                };
                for b in branches {
                    for x in &b.body {
                        self.check_equation(x, inner, sc);
                    }
                }
            }
            K::Call {
                function,
                arguments,
            } => {
                let name = dotted(function);
                self.check_call_place(&name, arguments, place, sc, e.span);
            }
        }
    }

    fn check_call_place(
        &mut self,
        name: &str,
        arguments: &'a ast::CallArguments,
        place: Place,
        sc: &Scope<'a>,
        span: Span,
    ) {
        match name {
            "assert" if !place.function && !place.nested && always_fails(arguments) => {
                self.section_error(
                    "this `assert` fails whenever the model runs: its condition is `false` (MLS 8.3.7)"
                        .into(),
                    span,
                );
            }
            "reinit" => {
                if !place.when {
                    self.section_error(
                        "`reinit` is only allowed inside `when` (MLS 8.3.6)".into(),
                        span,
                    );
                }
                if let Some(a) = arguments.positional.first() {
                    self.check_reinit_target(a, sc);
                }
            }
            "Connections.branch" | "Connections.root" | "Connections.potentialRoot"
                if place.when =>
            {
                self.section_error(
                    format!("`{name}` is not allowed inside `when` (MLS 9.4.1)"),
                    span,
                );
            }
            _ => {}
        }
    }

    /// The first argument of `reinit` is a Real variable (MLS 8.3.6).
    fn check_reinit_target(&mut self, a: &'a ast::Expr, sc: &Scope<'a>) {
        let ast::ExprKind::Ref(r) = &a.kind else {
            self.section_error(
                "the first argument of `reinit` must be a variable (MLS 8.3.6)".into(),
                a.span,
            );
            return;
        };
        if r.parts.len() != 1 || r.global {
            return;
        }
        let n = self.diags.len();
        let found = self.lookup_first(&sc.inst, &r.parts[0].name.name);
        self.diags.truncate(n);
        let Some(Found::Component { member, .. }) = found else {
            return;
        };
        if let Some(v @ (ast::Variability::Parameter | ast::Variability::Constant)) =
            member.clause.prefix.variability
        {
            let word = if v == ast::Variability::Parameter {
                "parameter"
            } else {
                "constant"
            };
            self.section_error(
                format!(
                    "`reinit` cannot change the {word} `{}`; it needs a continuous Real variable (MLS 8.3.6)",
                    member.name
                ),
                a.span,
            );
            return;
        }
        if let Some((class, _)) = self.type_dims(&member)
            && let ClassBody::Builtin(p) = class.body
            && p != Prim::Real
        {
            self.section_error(
                format!(
                    "`reinit` needs a Real variable, `{}` is not Real (MLS 8.3.6)",
                    member.name
                ),
                a.span,
            );
        }
    }

    fn check_statement(&mut self, s: &'a ast::Statement, place: Place, sc: &Scope<'a>) {
        use ast::StatementKind as K;
        match &s.kind {
            K::Assignment { target, .. } => self.check_assignment_target(target, place, sc),
            K::MultiAssignment { targets, .. } => {
                for t in targets.iter().flatten() {
                    if let ast::ExprKind::Ref(r) = &t.kind {
                        self.check_assignment_target(r, place, sc);
                    }
                }
            }
            K::Call {
                function,
                arguments,
            } => {
                let name = dotted(function);
                self.check_call_place(&name, arguments, place, sc, s.span);
            }
            K::Break => {
                if !place.in_loop {
                    self.section_error(
                        "`break` is only allowed inside `for` or `while` (MLS 11.2.8)".into(),
                        s.span,
                    );
                }
            }
            K::Return => {
                if !place.function {
                    self.section_error(
                        "`return` is only allowed in a function (MLS 11.2.9)".into(),
                        s.span,
                    );
                }
            }
            K::If {
                branches,
                else_branch,
            } => {
                let place = Place {
                    nested: true,
                    ..place
                };
                for b in branches {
                    for x in &b.body {
                        self.check_statement(x, place, sc);
                    }
                }
                for x in else_branch.iter().flatten() {
                    self.check_statement(x, place, sc);
                }
            }
            K::For { body, .. } | K::While { body, .. } => {
                let inner = Place {
                    in_loop: true,
                    nested: true,
                    ..place
                };
                for x in body {
                    self.check_statement(x, inner, sc);
                }
            }
            K::When { branches } => {
                self.check_when_place(place, s.span);
                let inner = Place {
                    when: true,
                    nested: true,
                    ..place
                };
                for b in branches {
                    for x in &b.body {
                        self.check_statement(x, inner, sc);
                    }
                }
            }
        }
    }

    /// An input of a function is read-only (MLS 12.2); so are parameters
    /// and constants of a model outside initial algorithms (MLS 3.8, 8.6).
    fn check_assignment_target(&mut self, r: &'a ast::ComponentRef, place: Place, sc: &Scope<'a>) {
        if r.global {
            return;
        }
        let n = self.diags.len();
        let found = self.lookup_first(&sc.inst, &r.parts[0].name.name);
        self.diags.truncate(n);
        let Some(Found::Component { member, .. }) = found else {
            return;
        };
        if place.function && member.clause.prefix.causality == Some(ast::Causality::Input) {
            self.section_error(
                format!(
                    "the input `{}` of a function cannot be assigned (MLS 12.2)",
                    member.name
                ),
                r.span,
            );
        } else if !place.function
            && !place.initial
            && let Some(v @ (ast::Variability::Parameter | ast::Variability::Constant)) =
                member.clause.prefix.variability
        {
            let word = if v == ast::Variability::Parameter {
                "parameter"
            } else {
                "constant"
            };
            self.section_error(
                format!(
                    "the {word} `{}` cannot be assigned in an algorithm (MLS 3.8)",
                    member.name
                ),
                r.span,
            );
        }
    }
}
