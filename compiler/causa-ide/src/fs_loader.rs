//! [`Loader`] on the real file system.
#![allow(
    clippy::disallowed_methods,
    reason = "this module is the one place below the binaries that touches std::fs (STYLE.md: no IO below causa-ide)"
)]

use crate::loader::{DirEntry, EntryKind, Loader};
use std::fs;
use std::io;
use std::path::Path;

/// Reads files and directories with `std::fs`. Symlinks are followed.
#[derive(Clone, Copy, Debug, Default)]
pub struct FsLoader;

impl Loader for FsLoader {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        fs::read(path)
    }

    fn list_dir(&self, path: &Path) -> io::Result<Vec<DirEntry>> {
        let mut entries = Vec::new();
        for entry in fs::read_dir(path)? {
            let entry = entry?;
            let Ok(name) = entry.file_name().into_string() else {
                continue;
            };
            let file_type = entry.file_type()?;
            let kind = if file_type.is_symlink() {
                self.entry_kind(&entry.path())
            } else if file_type.is_dir() {
                Some(EntryKind::Dir)
            } else if file_type.is_file() {
                Some(EntryKind::File)
            } else {
                None
            };
            if let Some(kind) = kind {
                entries.push(DirEntry { name, kind });
            }
        }
        Ok(entries)
    }

    fn entry_kind(&self, path: &Path) -> Option<EntryKind> {
        let meta = fs::metadata(path).ok()?;
        if meta.is_dir() {
            Some(EntryKind::Dir)
        } else if meta.is_file() {
            Some(EntryKind::File)
        } else {
            None
        }
    }
}
