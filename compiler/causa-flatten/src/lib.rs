//! Flattening: from the AST of a model and the classes it uses to one
//! [`flat::Model`].
//!
//! Input: a qualified model name and a [`ClassLibrary`] that hands out parsed
//! files by qualified class name (lazily; the session in `causa-ide` loads
//! them). Output: the flat model (or `None` when the model cannot be found)
//! and diagnostics.
//!
//! The work happens in two passes over one instance tree:
//! 1. *Structure* (`instantiate.rs`): classes are looked up (MLS 5.3),
//!    inherited and modified (MLS 7), components are instantiated with their
//!    array sizes and conditions evaluated (MLS 4.4.5, 4.5), `outer`
//!    elements bound to their `inner` (MLS 5.4). Every primitive component
//!    becomes a flat variable; bindings and equations are queued.
//! 2. *Translation* (`expr.rs`): bindings, equations and algorithms are
//!    translated in the scope they were written in, `for`-equations with
//!    `connect` unrolled, structural `if`-equations resolved; then
//!    `connect.rs` builds the connection sets (MLS 9.2), flow sums,
//!    unconnected flows, stream terms (MLS 15.2) and the overconstrained
//!    connection graph (MLS 9.4).
//!
//! Invariants:
//! - No IO: every class arrives through [`ClassLibrary`], and so does
//!   every compile-time external call (the session runs it).
//! - Never panics on user input: every failure is a diagnostic naming the
//!   construct with a span; unsupported constructs say "not supported yet".
//! - Values are never invented: an equation whose expression cannot be
//!   translated is left out, and a diagnostic says why.

mod check;
mod connect;
mod eval;
mod expandable;
mod expr;
mod instantiate;
mod interp;
mod lookup;
mod modify;
mod operators;

use causa_base::Diagnostic;
use causa_ir::{ast, flat};
use std::cell::RefCell;
use std::sync::Arc;

pub use lookup::BUILTIN_FUNCTIONS;

/// A parsed file, shared with the session that loaded it.
pub type SharedFile = Arc<dyn AsRef<ast::StoredDefinition> + Send + Sync>;

/// Where classes come from. The session implements it with lazy loading by
/// qualified name; the flattener never reads files.
pub trait ClassLibrary {
    /// The file that stores the class `qualified` itself as its (only)
    /// top-level class: `A` in `A.mo` or `A/package.mo`, `A.B` in `A/B.mo`
    /// or `A/B/package.mo`, or a standalone file defining top-level `A`.
    /// `None` if no such file exists; classes nested inside a file are
    /// found by the flattener itself.
    fn try_load_class(&self, qualified: &str) -> Option<SharedFile>;

    /// Runs the external "C" function `name` (MLS 12.9) at compile time
    /// on its external arguments, in the external clause's order; writes
    /// its output arguments in place and returns its return value. The
    /// session runs it natively and decides what may run here (a
    /// structural parameter's `Streams.readMatrixSize` of a MAT file: MLS
    /// 12.3 lets a parameter's binding call an impure function, which
    /// runs once, before simulation). `None`: the function cannot run
    /// here; `Some(Err)`: it ran and failed (a missing file or matrix).
    fn call_external(
        &self,
        _name: &str,
        _args: &mut [causa_ir::solve::ExtValue],
    ) -> Option<Result<Option<causa_ir::solve::ExtValue>, String>> {
        None
    }

    /// The file name a `modelica://` URI or a local file name stands for
    /// (MLS 13.5; `Modelica.Utilities.Files.loadResource`, whose
    /// implementation is tool specific). `None`: cannot be resolved.
    fn resolve_uri(&self, _uri: &str) -> Option<String> {
        None
    }
}

/// Options for [`flatten`].
#[derive(Clone, Debug)]
pub struct Config {
    /// Report the balanced-model check (MLS 4.7) as a warning.
    pub check_balance: bool,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            check_balance: true,
        }
    }
}

/// Flattens the model `name` (a qualified class name).
pub fn flatten(
    library: &dyn ClassLibrary,
    name: &str,
    config: &Config,
) -> (Option<flat::Model>, Vec<Diagnostic>) {
    let arena = Arena::default();
    let mut ctx = Ctx::new(library, &arena);
    let model = ctx.flatten_model(name, config);
    let mut diagnostics = ctx.diags;
    diagnostics.dedup();
    (model, diagnostics)
}

/// The top-level inputs of the model `name` that have no binding,
/// inherited ones included (MLS 7.1: the members of a class are its own
/// and its bases' elements); a conditional input whose condition is false
/// is absent (MLS 4.4.5). `None` when the class cannot be found.
pub fn unbound_inputs(library: &dyn ClassLibrary, name: &str) -> Option<Vec<String>> {
    let arena = Arena::default();
    let mut ctx = Ctx::new(library, &arena);
    ctx.unbound_top_inputs(name)
}

/// Keeps the loaded files alive for one flattening, so the instance tree
/// can borrow from them.
#[derive(Default)]
struct Arena {
    files: RefCell<Vec<SharedFile>>,
}

impl Arena {
    fn keep(&self, file: SharedFile) -> &ast::StoredDefinition {
        let ptr: *const ast::StoredDefinition = (*file).as_ref();
        self.files.borrow_mut().push(file);
        // SAFETY: the pointee lives in the `Arc`'s allocation, which is
        // never mutated (the AST is shared read-only) and never freed while
        // `self` holds the `Arc` in `files`, which only ever grows. The
        // returned reference cannot outlive `self`.
        unsafe { &*ptr }
    }
}

pub(crate) use instantiate::Ctx;

/// Levenshtein distance for "did you mean" hints.
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let cost = usize::from(ca != *cb);
            cur[j + 1] = (prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The closest of `candidates` to `name`, if close enough to suggest.
pub(crate) fn did_you_mean<'s>(
    name: &str,
    candidates: impl Iterator<Item = &'s str>,
) -> Option<String> {
    let limit = (name.len() / 3).max(1);
    candidates
        .filter(|c| *c != name)
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min()
        .map(|(_, c)| c.to_owned())
}
