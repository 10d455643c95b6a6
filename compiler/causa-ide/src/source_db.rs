//! The file table: one [`FileId`] per path, the file's text, its line index and
//! where it sits in a library.
//!
//! Text is stored as `Arc<str>` so snapshots share it. Bytes that are not
//! UTF-8 are decoded lossily (invalid sequences become U+FFFD) and the file
//! carries an `EP005` diagnostic; the lossy text is still parsed, so one bad
//! byte in a comment does not hide every other problem in the file.
//! MLS 13.4: "Each Modelica file in the file system is stored in UTF-8 format".

use crate::library::LibraryPlace;
use causa_base::{Diagnostic, FileId, LineIndex, Span, codes};
use std::collections::HashMap;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::{Component, Path, PathBuf};
use std::sync::{Arc, OnceLock};

/// One file's current contents.
#[derive(Clone, Debug)]
pub struct SourceFile {
    path: PathBuf,
    text: Arc<str>,
    /// Built on first use: an editor buffer changes on every keystroke,
    /// and most of its texts are never rendered by line.
    line_index: Arc<OnceLock<LineIndex>>,
    text_hash: u64,
    encoding_diagnostic: Option<Diagnostic>,
    place: Option<LibraryPlace>,
}

impl SourceFile {
    /// The path the file was first registered under (lexically normalised).
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn text(&self) -> &Arc<str> {
        &self.text
    }

    pub fn line_index(&self) -> &LineIndex {
        self.line_index.get_or_init(|| LineIndex::new(&self.text))
    }

    /// A hash of [`text`](Self::text); results cached per file are valid while
    /// it is unchanged.
    pub fn text_hash(&self) -> u64 {
        self.text_hash
    }

    /// `EP005` if the bytes were not valid UTF-8.
    pub fn encoding_diagnostic(&self) -> Option<&Diagnostic> {
        self.encoding_diagnostic.as_ref()
    }

    /// Where the file sits in a library, if it was loaded as part of one.
    pub fn place(&self) -> Option<&LibraryPlace> {
        self.place.as_ref()
    }
}

/// All files known to a session. Ids are dense and never reused; a path keeps
/// its id when its text changes.
#[derive(Clone, Debug, Default)]
pub struct SourceDb {
    files: Vec<SourceFile>,
    by_path: HashMap<PathBuf, FileId>,
}

impl SourceDb {
    pub fn new() -> SourceDb {
        SourceDb::default()
    }

    /// The id of `path` if it has been registered.
    pub fn try_file_id(&self, path: &Path) -> Option<FileId> {
        self.by_path.get(&normalize(path)).copied()
    }

    /// Registers or replaces the text of `path`.
    pub fn set_file_text(&mut self, path: &Path, text: Arc<str>) -> FileId {
        self.insert(path, text, None)
    }

    /// Registers or replaces the content of `path` from raw bytes, decoding
    /// them as UTF-8 (lossily, with `EP005`, if they are not).
    pub fn set_file_bytes(&mut self, path: &Path, bytes: &[u8]) -> FileId {
        let file = self.intern(path);
        let (text, diagnostic) = decode_utf8(file, bytes);
        self.insert(path, text, diagnostic)
    }

    /// Records where a file sits in a library; the `within` check uses it.
    pub fn set_place(&mut self, file: FileId, place: Option<LibraryPlace>) {
        self.files[file.0 as usize].place = place;
    }

    /// Appends a file registered in another database that was cloned
    /// from this one, keeping its id; `None` (and no change) when the id
    /// is not the next one here or the path is already registered.
    pub fn adopt(&mut self, file: FileId, source: &SourceFile) -> Option<FileId> {
        if file.0 as usize != self.files.len() || self.by_path.contains_key(&source.path) {
            return None;
        }
        self.by_path.insert(source.path.clone(), file);
        self.files.push(source.clone());
        Some(file)
    }

    /// The file behind `file`. Panics on an id from another database, which
    /// is a bug in the caller.
    pub fn file(&self, file: FileId) -> &SourceFile {
        &self.files[file.0 as usize]
    }

    pub fn path(&self, file: FileId) -> &Path {
        self.file(file).path()
    }

    pub fn text(&self, file: FileId) -> &Arc<str> {
        self.file(file).text()
    }

    pub fn line_index(&self, file: FileId) -> &LineIndex {
        self.file(file).line_index()
    }

    /// Every registered file, in registration order.
    pub fn files(&self) -> impl Iterator<Item = FileId> + '_ {
        (0..self.files.len() as u32).map(FileId)
    }

    pub fn len(&self) -> usize {
        self.files.len()
    }

    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    fn intern(&mut self, path: &Path) -> FileId {
        let key = normalize(path);
        if let Some(&id) = self.by_path.get(&key) {
            return id;
        }
        let id = FileId(self.files.len() as u32);
        self.files.push(SourceFile {
            path: key.clone(),
            text: Arc::from(""),
            line_index: Arc::new(OnceLock::new()),
            text_hash: hash_text(""),
            encoding_diagnostic: None,
            place: None,
        });
        self.by_path.insert(key, id);
        id
    }

    fn insert(&mut self, path: &Path, text: Arc<str>, diagnostic: Option<Diagnostic>) -> FileId {
        let file = self.intern(path);
        let entry = &mut self.files[file.0 as usize];
        entry.line_index = Arc::new(OnceLock::new());
        entry.text_hash = hash_text(&text);
        entry.text = text;
        entry.encoding_diagnostic = diagnostic;
        file
    }
}

fn hash_text(text: &str) -> u64 {
    let mut hasher = DefaultHasher::new();
    text.hash(&mut hasher);
    hasher.finish()
}

/// Removes `.` components so `./A.mo` and `A.mo` share one id. `..` is kept:
/// resolving it lexically is wrong across symlinks.
fn normalize(path: &Path) -> PathBuf {
    let normal: PathBuf = path
        .components()
        .filter(|c| !matches!(c, Component::CurDir))
        .collect();
    if normal.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        normal
    }
}

/// UTF-8 decoding with `EP005` on failure. The primary span covers the first
/// replacement character in the decoded text: everything before it was valid,
/// so its offset is the same in the bytes and in the text.
fn decode_utf8(file: FileId, bytes: &[u8]) -> (Arc<str>, Option<Diagnostic>) {
    match std::str::from_utf8(bytes) {
        Ok(text) => (Arc::from(text), None),
        Err(error) => {
            let start = error.valid_up_to();
            let invalid = bytes
                .utf8_chunks()
                .filter(|chunk| !chunk.invalid().is_empty())
                .count();
            let text = String::from_utf8_lossy(bytes);
            let span = Span::new(file, start..start + char::REPLACEMENT_CHARACTER.len_utf8());
            let sequences = if invalid == 1 {
                "1 invalid byte sequence was".to_owned()
            } else {
                format!("{invalid} invalid byte sequences were")
            };
            let diagnostic = Diagnostic::error(codes::EP005, "file is not valid UTF-8", span)
                .with_hint(format!(
                    "{sequences} replaced with U+FFFD; Modelica files are UTF-8 (MLS 13.4)"
                ));
            (Arc::from(text.as_ref()), Some(diagnostic))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_keep_their_id_and_dot_components_do_not_matter() {
        let mut db = SourceDb::new();
        let a = db.set_file_text(Path::new("./lib/A.mo"), Arc::from("model A end A;"));
        let b = db.set_file_text(Path::new("lib/A.mo"), Arc::from("model B end B;"));
        assert_eq!(a, b);
        assert_eq!(db.len(), 1);
        assert_eq!(&**db.text(a), "model B end B;");
        assert_eq!(db.try_file_id(Path::new("lib/./A.mo")), Some(a));
        assert_eq!(db.try_file_id(Path::new("lib/B.mo")), None);
    }

    #[test]
    fn invalid_utf8_is_decoded_lossily_with_ep005() {
        let mut db = SourceDb::new();
        let file = db.set_file_bytes(Path::new("bad.mo"), b"model A // caf\xe9\xe9\n end A;\xff");
        let source = db.file(file);
        assert_eq!(
            &**source.text(),
            "model A // caf\u{fffd}\u{fffd}\n end A;\u{fffd}"
        );
        let diagnostic = source.encoding_diagnostic().expect("EP005");
        assert_eq!(diagnostic.code, codes::EP005);
        assert_eq!(diagnostic.span, Some(Span::new(file, 14..17)));
        assert!(diagnostic.hints[0].starts_with("3 invalid byte sequences"));

        let same = db.set_file_bytes(Path::new("bad.mo"), b"model A end A;");
        assert_eq!(same, file);
        assert!(db.file(file).encoding_diagnostic().is_none());
    }
}
