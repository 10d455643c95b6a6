//! The one diagnostic type. Shape after Ruff's `ruff_db::diagnostic` and
//! Typst's `diag.rs`: a code, a severity, a terse message, a primary span,
//! secondary labels and hints.

use crate::Span;
use serde::{Deserialize, Serialize};
use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
    Info,
}

/// A stable diagnostic code such as `EP001`. The prefix names the phase that
/// reports it (STYLE.md: `EP` parse, `ER` resolve, `ET` type, `EI` instantiate,
/// `EF` flatten, `ED` DAE, `ES` solve, `EC` codegen, `EX` simulation, `W…`
/// warnings). Codes are never reused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct Code(pub &'static str);

impl Code {
    pub fn as_str(self) -> &'static str {
        self.0
    }
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }
}

/// Every code Causa reports, with a one-line summary. New codes are appended;
/// none is ever renumbered or reused.
pub mod codes {
    use super::Code;

    /// Syntax error: unexpected text where the grammar expects something else.
    pub const EP001: Code = Code("EP001");
    /// Syntax error: a required token or construct is missing.
    pub const EP002: Code = Code("EP002");
    /// A `end Name;` closes a class with a different name (MLS A.2.2).
    pub const EP003: Code = Code("EP003");
    /// A lexical error inside a token (bad escape, unterminated string or comment).
    pub const EP004: Code = Code("EP004");
    /// The file is not valid UTF-8 (MLS 2.1 requires UTF-8 source).
    pub const EP005: Code = Code("EP005");
    /// Parsing gave up on an input that is too deeply nested.
    pub const EP006: Code = Code("EP006");

    /// Library loading: a file or directory could not be read.
    pub const EL001: Code = Code("EL001");
    /// Library loading: a `within` clause disagrees with the file's place in the library.
    pub const EL002: Code = Code("EL002");
    /// Library loading: a library file does not store exactly one class named
    /// after the file (MLS 13.4.1, 13.4.2).
    pub const EL003: Code = Code("EL003");
    /// Library loading: `package.order` names an entry that does not exist.
    pub const WL001: Code = Code("WL001");

    /// Resolve: a name that no enclosing scope, import or library defines (MLS 5.3).
    pub const ER001: Code = Code("ER001");
    /// Resolve: a modifier names an element the class does not have (MLS 7.2).
    pub const ER002: Code = Code("ER002");
    /// Resolve: a name denotes a component where a class is needed, or the reverse.
    pub const ER003: Code = Code("ER003");
    /// Resolve: the model to flatten does not exist.
    pub const ER004: Code = Code("ER004");
    /// Type: an expression has the wrong type or shape for its place (MLS 6).
    pub const ET001: Code = Code("ET001");
    /// Instantiate: a construct the front end does not support yet.
    pub const EI001: Code = Code("EI001");
    /// Instantiate: a structural expression (array size, condition, range) cannot be evaluated (MLS 4.5).
    pub const EI002: Code = Code("EI002");
    /// Instantiate: the instance tree is recursive or too deep.
    pub const EI003: Code = Code("EI003");
    /// Instantiate: a partial class is instantiated (MLS 4.7).
    pub const EI004: Code = Code("EI004");
    /// Instantiate: an `outer` element has no matching `inner` (MLS 5.4).
    pub const EI005: Code = Code("EI005");
    /// Flatten: a `connect` argument is not a connector, or the connectors do not match (MLS 9.3).
    pub const EF001: Code = Code("EF001");
    /// Flatten: an overconstrained connection graph is inconsistent (MLS 9.4).
    pub const EF002: Code = Code("EF002");
    /// Flatten: the model is not balanced: equation and unknown counts differ (MLS 4.7).
    pub const WF001: Code = Code("WF001");
    /// Resolve: a lookup or access rule is broken: protected element, non-package, import (MLS 4.1, 5).
    pub const ER005: Code = Code("ER005");
    /// Instantiate: a specialized-class rule is broken (MLS 4.6, 7.1.3, 12.2).
    pub const EI006: Code = Code("EI006");
    /// Instantiate: a prefix is not allowed where it is written (MLS 4.4.2).
    pub const EI007: Code = Code("EI007");
    /// Instantiate: a name is declared twice or is reserved (MLS 4.2, 4.8).
    pub const EI008: Code = Code("EI008");
    /// Instantiate: a modification is not allowed: final, duplicate, redeclaration (MLS 7.2, 7.3).
    pub const EI009: Code = Code("EI009");
    /// Type: a variability rule is broken (MLS 3.8).
    pub const ET002: Code = Code("ET002");
    /// Flatten: an equation or statement is not allowed where it is written (MLS 8, 11).
    pub const EF003: Code = Code("EF003");

    /// DAE: a construct the DAE phase does not support yet.
    pub const ED001: Code = Code("ED001");
    /// DAE: the system is over- or under-determined (equation and unknown counts differ).
    pub const ED002: Code = Code("ED002");
    /// DAE: the system is structurally singular (structural index > 1 included).
    pub const ED003: Code = Code("ED003");
    /// DAE: a parameter or constant that the equations use has no value.
    pub const ED004: Code = Code("ED004");
    /// DAE: the initialization is under-determined; states start at their start values.
    pub const WD001: Code = Code("WD001");
    /// DAE: the initialization is over-determined; a redundant initial equation is left out and checked after it.
    pub const WD003: Code = Code("WD003");
    /// DAE: an `assert` whose condition the parameters decide is false (MLS 8.3.7).
    pub const ED006: Code = Code("ED006");
    /// DAE: an `assert` of level warning whose condition the parameters decide is false.
    pub const WD002: Code = Code("WD002");
    /// Solve: a construct the Solver IR lowering does not support yet.
    pub const ES001: Code = Code("ES001");
    /// Solve: an initial equation cannot be used to compute the initial state.
    pub const ES002: Code = Code("ES002");
    /// Simulation: the simulation failed (integrator, event iteration, non-finite values).
    pub const EX001: Code = Code("EX001");
    /// Simulation: an `assert` of level warning became false during the run (MLS 8.3.7).
    pub const WX001: Code = Code("WX001");
    /// Simulation: `terminate()` ended the run (MLS 8.3.8).
    pub const IX001: Code = Code("IX001");
    /// Codegen: the target cannot express a feature the model uses (events, discrete variables, …).
    pub const EC001: Code = Code("EC001");
    /// Codegen: the target needs an explicit ODE, but an algebraic loop is not solved explicitly.
    pub const EC002: Code = Code("EC002");
    /// Codegen: an expression has no translation in the target (a function call, an array, …).
    pub const EC003: Code = Code("EC003");
    /// Codegen: a template failed to render (a bug in the target's templates).
    pub const EC004: Code = Code("EC004");

    /// All codes with their summaries, for `causa` documentation and tests.
    pub const ALL: &[(Code, &str)] = &[
        (EP001, "unexpected text"),
        (EP002, "missing token or construct"),
        (EP003, "mismatched end name"),
        (EP004, "malformed token"),
        (EP005, "file is not UTF-8"),
        (EP006, "nesting too deep"),
        (EL001, "cannot read library file"),
        (EL002, "within clause does not match library location"),
        (
            EL003,
            "library file does not store exactly one class named after it",
        ),
        (WL001, "package.order names a missing entry"),
        (ER001, "unknown name"),
        (ER002, "modifier of a non-existent element"),
        (ER003, "wrong kind of element"),
        (ER004, "model not found"),
        (ET001, "type mismatch"),
        (EI001, "not supported yet"),
        (EI002, "structural expression cannot be evaluated"),
        (EI003, "recursive or too deep instance tree"),
        (EI004, "partial class instantiated"),
        (EI005, "outer element without inner"),
        (EF001, "invalid connection"),
        (EF002, "inconsistent connection graph"),
        (WF001, "unbalanced model"),
        (ER005, "lookup or access rule broken"),
        (EI006, "specialized-class rule broken"),
        (EI007, "prefix not allowed here"),
        (EI008, "duplicate or reserved name"),
        (EI009, "modification not allowed"),
        (ET002, "variability rule broken"),
        (EF003, "equation or statement not allowed here"),
        (ED001, "not supported in simulation yet"),
        (ED002, "over- or under-determined system"),
        (ED003, "structurally singular system"),
        (ED004, "parameter without a value"),
        (WD001, "under-determined initialization"),
        (WD003, "redundant initial equation"),
        (ED006, "assertion failed"),
        (WD002, "assertion warning"),
        (ES001, "not supported by the solver lowering yet"),
        (ES002, "unusable initial equation"),
        (EX001, "simulation failed"),
        (WX001, "assertion warning during simulation"),
        (IX001, "terminated by the model"),
        (EC001, "feature not supported by the target"),
        (EC002, "algebraic loop in an ODE-only target"),
        (EC003, "expression without a translation in the target"),
        (EC004, "template error"),
    ];
}

/// A secondary span with a message, shown beside the primary one.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Diagnostic {
    pub code: Code,
    pub severity: Severity,
    /// One terse phrase, lower case, no trailing period.
    pub message: String,
    /// Where the problem is. `None` only for problems with no source location
    /// (e.g. an unreadable library directory named on the command line).
    pub span: Option<Span>,
    pub labels: Vec<Label>,
    pub hints: Vec<String>,
}

impl Diagnostic {
    pub fn error(code: Code, message: impl Into<String>, span: Span) -> Diagnostic {
        Diagnostic::new(code, Severity::Error, message, Some(span))
    }

    pub fn warning(code: Code, message: impl Into<String>, span: Span) -> Diagnostic {
        Diagnostic::new(code, Severity::Warning, message, Some(span))
    }

    pub fn new(
        code: Code,
        severity: Severity,
        message: impl Into<String>,
        span: Option<Span>,
    ) -> Diagnostic {
        Diagnostic {
            code,
            severity,
            message: message.into(),
            span,
            labels: Vec::new(),
            hints: Vec::new(),
        }
    }

    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
        });
        self
    }

    pub fn with_hint(mut self, hint: impl Into<String>) -> Diagnostic {
        self.hints.push(hint.into());
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}
