//! Causa's intermediate representations, as plain data.
//!
//! - [`ast`]: one file's abstract syntax tree (MLS Appendix A), produced by
//!   `causa-lower`; [`print`] writes it back as Modelica text.
//! - [`flat`]: a flattened model (one namespace of variables, equations,
//!   functions), produced by `causa-flatten`; its `Display` is Base Modelica.
//! - [`dae`]: the hybrid DAE (MLS Appendix B), produced by `causa-dae`.
//! - [`solve`]: the Solver IR, straight-line register programs for residuals,
//!   right-hand sides, zero crossings and event updates, read by `causa-sim`.
//!
//! Invariant: this crate is plain data. The only logic allowed is read-only
//! traversal (printing, span queries); phases live in their own crates.

pub mod ast;
pub mod dae;
pub mod flat;
pub mod print;
pub mod solve;
