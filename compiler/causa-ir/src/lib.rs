//! Causa's intermediate representations, as plain data.
//!
//! - [`ast`]: one file's abstract syntax tree (MLS Appendix A), produced by
//!   `causa-lower`; [`print`] writes it back as Modelica text.
//! - [`flat`]: a flattened model (one namespace of variables, equations,
//!   functions), produced by `causa-flatten`; its `Display` is Base Modelica.
//!
//! Invariant: this crate is plain data. The only logic allowed is read-only
//! traversal (printing, span queries); phases live in their own crates.

pub mod ast;
pub mod flat;
pub mod print;
