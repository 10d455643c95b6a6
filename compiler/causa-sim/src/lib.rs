//! Causa's simulator: it executes the Solver IR.
//!
//! Input: a [`causa_ir::solve::Model`]. Output: a [`SimResult`] (names,
//! time vector, series) with CSV and MAT v4 writers, or a [`SimError`]
//! naming the span and the simulation time.
//!
//! - [`exec`]: the [`exec::Backend`] trait and the interpreter; [`jit`]: the
//!   Cranelift backend (same bits as the interpreter), with a fallback to
//!   the interpreter that states its reason.
//! - [`ad`]: forward-mode AD (Jacobian-vector programs) and structural
//!   Jacobian sparsity.
//! - [`system`]: a model's compiled programs as `f(t, u)`, `J·v`, mass
//!   matrix, zero crossings, event update and outputs.
//! - [`rk45`]: Dormand–Prince 5(4) with dense output; [`implicit`]: diffsol
//!   BDF, ESDIRK34 and TR-BDF2 fed the AD Jacobian.
//! - [`simulate`]: the hybrid driver: state events (root finding on the
//!   dense output), time events hit exactly, event iteration (MLS 8.6),
//!   reinit (MLS 8.3.6), both sides of every event in the result.
//! - [`build`]: a small builder for hand-written Solver IR (tests, benches).
//!
//! Invariants:
//! - This crate is the only home of cranelift and diffsol.
//! - It reads the IR and never changes it: transforms produce new programs.
//! - No file IO: writers take any `std::io::Write`.

pub mod ad;
mod algebraic;
/// The simulator's dense LU (row-major, partial pivoting), for callers that
/// solve small systems the way the simulator does.
pub use algebraic::lu_solve;
pub mod build;
pub mod delay;
pub mod exec;
pub mod fninterp;
pub mod functions;
mod homotopy;
pub mod implicit;
pub mod init;
pub mod jit;
mod math;
pub mod result;
pub mod rk45;
mod rowmix;
pub mod simulate;
pub mod sparse_lu;
pub mod system;

pub use result::SimResult;
pub use simulate::{Method, SimConfig, SimStats, simulate};

use causa_base::Span;
use std::fmt;

/// What a run reports besides its result: an `assert` of level warning
/// that stopped holding, or the `terminate` that ended it (MLS 8.3.7/8.3.8).
#[derive(Clone, Debug, PartialEq)]
pub struct SimNote {
    pub kind: NoteKind,
    pub message: String,
    pub span: Option<Span>,
    pub time: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoteKind {
    Warning,
    Terminated,
}

/// A simulation failure: what went wrong, where in the source, and when.
#[derive(Clone, Debug, PartialEq)]
pub struct SimError {
    pub message: String,
    pub span: Option<Span>,
    pub time: Option<f64>,
}

impl SimError {
    pub fn new(message: impl Into<String>) -> SimError {
        SimError {
            message: message.into(),
            span: None,
            time: None,
        }
    }

    pub fn at(mut self, span: Option<Span>) -> SimError {
        if self.span.is_none() {
            self.span = span;
        }
        self
    }

    pub fn at_time(mut self, time: f64) -> SimError {
        if self.time.is_none() {
            self.time = Some(time);
        }
        self
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.message)?;
        if let Some(t) = self.time {
            write!(f, " at time {t}")?;
        }
        Ok(())
    }
}

impl std::error::Error for SimError {}
