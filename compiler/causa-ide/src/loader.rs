//! The IO boundary. Every byte of source and every directory listing reaches
//! Causa through a [`Loader`], like Gleam's IO traits and Typst's `World`: the
//! CLI uses [`FsLoader`](crate::FsLoader), tests and the server may use their
//! own.
//!
//! Invariant: nothing below `causa-ide` does IO; this trait is the only way
//! text enters the compiler.

use std::io;
use std::path::Path;

/// What a path names, as far as library loading cares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EntryKind {
    File,
    Dir,
}

/// One entry of a directory listing.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct DirEntry {
    /// The entry's file name (no directory part). Names that are not valid
    /// UTF-8 are never listed: they cannot be Modelica identifiers.
    pub name: String,
    pub kind: EntryKind,
}

/// Read access to files and directories.
pub trait Loader: Send + Sync {
    /// The whole content of a file.
    fn read(&self, path: &Path) -> io::Result<Vec<u8>>;

    /// The entries of a directory, in no particular order. Entries that are
    /// neither files nor directories (after following symlinks) are left out.
    fn list_dir(&self, path: &Path) -> io::Result<Vec<DirEntry>>;

    /// Whether `path` exists, and as what. `None` if it does not exist or
    /// cannot be inspected.
    fn entry_kind(&self, path: &Path) -> Option<EntryKind>;

    fn is_file(&self, path: &Path) -> bool {
        self.entry_kind(path) == Some(EntryKind::File)
    }

    fn is_dir(&self, path: &Path) -> bool {
        self.entry_kind(path) == Some(EntryKind::Dir)
    }
}
