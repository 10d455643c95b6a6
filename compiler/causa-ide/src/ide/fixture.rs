//! Cursor-marker fixtures for the IDE tests (rust-analyzer's `$0`): the
//! text of a test file with `$0` where the cursor is.

use crate::{AnalysisHost, Change, FsLoader, LibraryRoots};
use causa_base::FileId;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub const MARKER: &str = "$0";

/// The fixture libraries (`test-fixtures/lib`, with MiniLib).
pub fn fixture_libs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../test-fixtures/lib")
}

/// A host with the fixture libraries on the path and `text` (marker
/// removed) open as `/workspace/test.mo`; returns the cursor offset.
pub fn open(text: &str) -> (AnalysisHost, FileId, usize) {
    let offset = text.find(MARKER).unwrap_or(text.len());
    let clean = text.replacen(MARKER, "", 1);
    let mut roots = LibraryRoots::new();
    roots
        .add_dir(&FsLoader, &fixture_libs())
        .expect("fixture root");
    let mut host = AnalysisHost::new(Arc::new(FsLoader), roots);
    let mut change = Change::new();
    change.set_file_text("/workspace/test.mo", clean);
    host.apply_change(change);
    let file = host
        .db()
        .try_file_id(Path::new("/workspace/test.mo"))
        .expect("opened");
    (host, file, offset)
}
