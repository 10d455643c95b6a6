//! The orchestration layer between the compiler phases and their users (the
//! `causa` CLI now, the language server later).
//!
//! Input: paths and editor texts, library roots, and a [`Loader`] for IO.
//! Output: per-file analyses ([`FileAnalysis`]: parse, AST, diagnostics) and
//! [`CheckReport`]s, cached in an [`AnalysisHost`] and read through
//! [`Analysis`] snapshots.
//!
//! - [`Loader`] / [`FsLoader`]: the IO boundary.
//! - [`SourceDb`]: one [`FileId`](causa_base::FileId) per path, the text as
//!   `Arc<str>`, its line index, `EP005` for files that are not UTF-8.
//! - [`LibraryRoots`] and the [`library`] module: `MODELICAPATH` and `--lib`
//!   roots, top-level package discovery, `package.order` walks and lookup of
//!   the file that holds a qualified class name (MLS 13.3, 13.4, 18.8.2).
//! - [`AnalysisHost`]: chains `causa_syntax::parse` and `causa_lower::lower`,
//!   caches results by text hash, checks `within` clauses (`EL002`) and
//!   `package.order` entries (`WL001`).
//!
//! Invariants:
//! - No IO below this crate: compiler crates get text from here, and here
//!   only the [`Loader`] touches the file system.
//! - Phases never call each other; this crate chains them.
//! - Library loading is lazy: discovering packages and locating a class read
//!   directory listings only; a `.mo` file is read when it is analysed.
#![deny(clippy::unwrap_used)]

pub mod codegen;
pub mod compare;
pub mod coverage;
mod flatten;
mod fs_loader;
mod host;
pub mod ide;
pub mod library;
mod loader;
pub mod rerun;
pub mod results;
pub mod simulate;
mod source_db;
mod table_files;

pub use causa_syntax::format;
pub use flatten::{FlatResult, Flattener};
pub use fs_loader::FsLoader;
pub use host::{Analysis, AnalysisHost, Change, CheckReport, CheckedFile, FileAnalysis, FileKind};
pub use library::{LibraryRoots, LoadError};
pub use loader::{DirEntry, EntryKind, Loader};
pub use source_db::{SourceDb, SourceFile};
