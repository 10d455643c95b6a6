//! `causa lsp`: the Causa language server over stdio, on tower-lsp-server
//! (the maintained fork of tower-lsp: LSP 3.17 types, native `async fn`).
//!
//! Input: LSP traffic on stdin. Output: LSP traffic on stdout, a log on
//! stderr. The compiler session is one [`causa_ide::AnalysisHost`] per
//! server; this crate only converts between the protocol and `causa-ide`.
//!
//! Invariants:
//! - This is the only crate that speaks LSP; tower-lsp-server, tokio and
//!   ropey live here and nowhere else.
//! - stdout carries only protocol traffic (`print_stdout` is denied).
//! - Byte offsets become UTF-16 positions only in [`convert`].
//! - Every handler is isolated ([`dispatch`]): a panic becomes an error
//!   response and a log line. Compiler work runs on `spawn_blocking`; the
//!   state lock is a std mutex never held across `.await`.
//! - Each edit bumps a revision; diagnostics are debounced, and results
//!   computed for an old revision are dropped, not published.
//! - Library loading is lazy: `initialize` reads only directory listings.

mod config;
mod convert;
mod diagnostics;
mod dispatch;
mod document;
mod features;
mod navigation;
mod server;
mod transport;

pub use server::run_stdio;
