//! The session: [`AnalysisHost`] owns the inputs (file texts, library roots,
//! the loader) and hands out [`Analysis`] snapshots that compute results on
//! demand and cache them.
//!
//! Results are cached per file and keyed by the hash of the file's text (and
//! its library place), as STYLE.md asks: start without salsa, cache parses by
//! text hash, and keep the cache behind `apply_change` and snapshots so an
//! incremental engine can replace it without touching the server.
//!
//! Invariant: phases never call each other; this module chains them
//! (`causa_syntax::parse`, then `causa_lower::lower`).

use crate::library::{
    self, ClassSource, LibraryFile, LibraryListing, LibraryPlace, LibraryRoots, LoadError,
    PackageOrder, TopLevelPackage,
};
use crate::loader::Loader;
use crate::source_db::{SourceDb, SourceFile};
use causa_base::{Diagnostic, FileId, Severity, Span, codes};
use causa_ir::ast;
use causa_syntax::Parse;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

/// Everything known about one file at one text.
#[derive(Debug)]
pub struct FileAnalysis {
    pub file: FileId,
    /// The tree-sitter parse of `text`: the one the analysis used when it
    /// went through tree-sitter (an editor buffer's, or a file the direct
    /// parser gave up on), else made on the first [`parse`](Self::parse).
    parse: OnceLock<Parse>,
    text: Arc<str>,
    pub ast: ast::StoredDefinition,
    /// All of the file's diagnostics, in source order: encoding (`EP005`),
    /// syntax (`EP…`), lowering, and library placement (`EL002`).
    pub diagnostics: Vec<Diagnostic>,
    /// For an editor buffer: the text and what its lowering recorded, so
    /// the lowering of the next version reuses the items an edit left
    /// alone (`causa_lower::lower_incremental`).
    incremental: Option<(Arc<str>, causa_lower::Reuse)>,
}

impl FileAnalysis {
    /// The file's tree-sitter parse (for the editor features that walk the
    /// syntax tree). A file read by the direct parser is parsed with
    /// tree-sitter here, once, on the first call.
    pub fn parse(&self) -> &Parse {
        self.parse
            .get_or_init(|| causa_syntax::parse(self.file, &self.text))
    }

    /// Whether the file has a syntax error. Cheap: a file read by the
    /// direct parser has none, and is not parsed again to say so.
    pub fn has_syntax_errors(&self) -> bool {
        self.parse
            .get()
            .is_some_and(|p| p.diagnostics.iter().any(Diagnostic::is_error))
    }
}

/// One file's result at one text. The cell is filled by the first
/// snapshot that asks; others asking for the same text meanwhile wait for
/// it instead of lowering the file a second time (an editor's request and
/// its diagnostics run usually ask for the just-edited file together).
struct CacheEntry {
    text_hash: u64,
    place: Option<LibraryPlace>,
    analysis: Arc<OnceLock<Arc<FileAnalysis>>>,
}

type Cache = HashMap<FileId, CacheEntry>;

/// Edits to the inputs, applied at once by [`AnalysisHost::apply_change`].
#[derive(Clone, Debug, Default)]
pub struct Change {
    opened: Vec<(PathBuf, Arc<str>)>,
    parsed: Vec<(PathBuf, Arc<str>, Parse)>,
    closed: Vec<PathBuf>,
}

impl Change {
    pub fn new() -> Change {
        Change::default()
    }

    /// The text of `path` is now `text` (an editor buffer). It overrides the
    /// file on disk until [`close_file`](Self::close_file).
    pub fn set_file_text(&mut self, path: impl Into<PathBuf>, text: impl Into<Arc<str>>) {
        self.opened.push((path.into(), text.into()));
    }

    /// Like [`set_file_text`](Self::set_file_text), with the parse of
    /// `text` already made (the server reparses incrementally per edit);
    /// analysis reuses it instead of parsing again.
    pub fn set_file_text_parsed(
        &mut self,
        path: impl Into<PathBuf>,
        text: impl Into<Arc<str>>,
        parse: Parse,
    ) {
        self.parsed.push((path.into(), text.into(), parse));
    }

    /// `path` is no longer edited; its next load reads the disk again.
    pub fn close_file(&mut self, path: impl Into<PathBuf>) {
        self.closed.push(path.into());
    }
}

/// Owns a session's inputs. Mutation happens here; reads go through
/// [`Analysis`] snapshots.
pub struct AnalysisHost {
    loader: Arc<dyn Loader>,
    roots: LibraryRoots,
    db: Arc<SourceDb>,
    /// Files whose text came from an editor, not the loader.
    overlays: HashSet<FileId>,
    /// Parses handed in with editor texts, keyed by the text's hash.
    parses: Arc<HashMap<FileId, (u64, Parse)>>,
    cache: Arc<Mutex<Cache>>,
}

impl AnalysisHost {
    pub fn new(loader: Arc<dyn Loader>, roots: LibraryRoots) -> AnalysisHost {
        AnalysisHost {
            loader,
            roots,
            db: Arc::new(SourceDb::new()),
            overlays: HashSet::new(),
            parses: Arc::new(HashMap::new()),
            cache: Arc::new(Mutex::new(Cache::new())),
        }
    }

    pub fn loader(&self) -> &dyn Loader {
        &*self.loader
    }

    /// The loader, shared (for readers that outlive a borrow, such as the
    /// table files of a DAE build).
    pub fn shared_loader(&self) -> Arc<dyn Loader> {
        Arc::clone(&self.loader)
    }

    pub fn roots(&self) -> &LibraryRoots {
        &self.roots
    }

    pub fn set_roots(&mut self, roots: LibraryRoots) {
        self.roots = roots;
    }

    pub fn db(&self) -> &SourceDb {
        &self.db
    }

    /// A snapshot of the current inputs. It stays valid (and consistent)
    /// while the host changes; results it computes are shared with later
    /// snapshots whose text is the same.
    pub fn analysis(&self) -> Analysis {
        Analysis {
            db: Arc::clone(&self.db),
            parses: Arc::clone(&self.parses),
            cache: Arc::clone(&self.cache),
        }
    }

    pub fn apply_change(&mut self, change: Change) {
        let db = Arc::make_mut(&mut self.db);
        for (path, text) in change.opened {
            let file = db.set_file_text(&path, text);
            self.overlays.insert(file);
            Arc::make_mut(&mut self.parses).remove(&file);
        }
        for (path, text, parse) in change.parsed {
            let file = db.set_file_text(&path, text);
            self.overlays.insert(file);
            let hash = db.file(file).text_hash();
            Arc::make_mut(&mut self.parses).insert(file, (hash, parse));
        }
        for path in change.closed {
            if let Some(file) = db.try_file_id(&path) {
                self.overlays.remove(&file);
                Arc::make_mut(&mut self.parses).remove(&file);
            }
        }
    }

    /// A copy of the inputs that shares this host's result cache, for work
    /// that must not hold the session while it runs (the server flattens
    /// on a fork). Files the fork loads get ids after this host's; see
    /// [`adopt_files`](Self::adopt_files).
    pub fn fork(&self) -> AnalysisHost {
        AnalysisHost {
            loader: Arc::clone(&self.loader),
            roots: self.roots.clone(),
            db: Arc::clone(&self.db),
            overlays: self.overlays.clone(),
            parses: Arc::clone(&self.parses),
            cache: Arc::clone(&self.cache),
        }
    }

    /// Takes over the files that `fork` registered after it was forked
    /// when this host had `base_len` files, so the files stay loaded.
    /// Only possible while this host registered no file since; returns
    /// whether the fork's file ids are valid here.
    pub fn adopt_files(&mut self, fork: &AnalysisHost, base_len: usize) -> bool {
        if self.db.len() != base_len {
            return fork.db.len() == base_len;
        }
        if fork.db.len() == base_len {
            return true;
        }
        let db = Arc::make_mut(&mut self.db);
        for file in (base_len..fork.db.len()).map(|i| FileId(i as u32)) {
            if db.adopt(file, fork.db.file(file)).is_none() {
                return false;
            }
        }
        true
    }

    /// `path` changed on disk (created, changed or deleted outside the
    /// editor): a registered file that no editor holds takes the disk's
    /// text again (a deleted or unreadable one becomes empty, so nothing
    /// resolves to it any more). Results cached for the old text, the
    /// flattener's included, are recomputed on their next use (they are
    /// keyed by text hash). Returns whether the session's text changed.
    pub fn refresh_from_disk(&mut self, path: &Path) -> bool {
        let Some(file) = self.db.try_file_id(path) else {
            return false;
        };
        if self.overlays.contains(&file) {
            return false;
        }
        let bytes = self.loader.read(path).unwrap_or_default();
        if self.db.file(file).encoding_diagnostic().is_none()
            && self.db.text(file).as_bytes() == bytes.as_slice()
        {
            return false;
        }
        Arc::make_mut(&mut self.db).set_file_bytes(path, &bytes);
        true
    }

    /// Reads `path` through the loader (unless an editor holds it) and
    /// registers it as a file outside any library.
    pub fn load_file(&mut self, path: &Path) -> Result<FileId, LoadError> {
        self.load(path, None)
    }

    /// Reads a library file and records the class it must define, so its
    /// `within` clause is checked.
    pub fn load_library_file(&mut self, file: &LibraryFile) -> Result<FileId, LoadError> {
        self.load(&file.path, Some(file.place.clone()))
    }

    fn load(&mut self, path: &Path, place: Option<LibraryPlace>) -> Result<FileId, LoadError> {
        let known = self.db.try_file_id(path);
        let file = match known {
            Some(file) if self.overlays.contains(&file) => file,
            _ => {
                let bytes = self
                    .loader
                    .read(path)
                    .map_err(|error| LoadError::io(path, &error))?;
                // Unchanged on disk: keep the text, its hash and line index
                // (rebuilding them was most of a hover's time in big
                // library files), and share the table with snapshots.
                match known {
                    Some(file)
                        if self.db.file(file).encoding_diagnostic().is_none()
                            && self.db.text(file).as_bytes() == bytes.as_slice() =>
                    {
                        file
                    }
                    _ => Arc::make_mut(&mut self.db).set_file_bytes(path, &bytes),
                }
            }
        };
        if place.is_some() && self.db.file(file).place() != place.as_ref() {
            Arc::make_mut(&mut self.db).set_place(file, place);
        }
        Ok(file)
    }

    /// Where the class `qualified` may be defined (no file is read).
    pub fn try_locate_class(&self, qualified: &str) -> Option<ClassSource> {
        self.roots.try_locate_class(&*self.loader, qualified)
    }

    /// Every file of `package`, in load order; reads only listings and
    /// `package.order` files.
    pub fn list_library(&mut self, package: &TopLevelPackage) -> LibraryListing {
        let db = Arc::make_mut(&mut self.db);
        library::list_library_files(&*self.loader, db, package)
    }

    /// `WL001` for the entries of a `package.order` that exist nowhere.
    pub fn package_order_diagnostics(&mut self, order: &PackageOrder) -> Vec<Diagnostic> {
        // Usually loaded already, by `check_library`.
        let loaded = self.db.try_file_id(&order.package_file);
        let Some(package_file) = loaded.or_else(|| self.load(&order.package_file, None).ok())
        else {
            // A missing package.mo is reported where the files are loaded.
            return Vec::new();
        };
        let analysis = self.analysis().file(package_file);
        let declared = declared_names(&analysis.ast);
        library::missing_order_entries(order, |name| declared.contains(&name))
    }

    /// Loads and analyses standalone files (the `FILE` arguments of `causa
    /// check`).
    pub fn check_paths(&mut self, paths: &[PathBuf]) -> CheckReport {
        let mut report = CheckReport::default();
        for path in paths {
            match self.load_file(path) {
                Ok(file) => report.add_modelica(file, &self.analysis()),
                Err(error) => report.load_errors.push(error),
            }
        }
        report
    }

    /// Loads and analyses every file of `package`, plus its `package.order`
    /// files.
    pub fn check_library(&mut self, package: &TopLevelPackage) -> CheckReport {
        let listing = self.list_library(package);
        let mut report = CheckReport {
            load_errors: listing.errors.clone(),
            ..CheckReport::default()
        };
        for file in &listing.files {
            match self.load_library_file(file) {
                Ok(id) => report.add_modelica(id, &self.analysis()),
                Err(error) => report.load_errors.push(error),
            }
        }
        for order in &listing.orders {
            let diagnostics = self.package_order_diagnostics(order);
            report.add(CheckedFile {
                file: order.order_file,
                kind: FileKind::PackageOrder,
                diagnostics,
            });
        }
        report
    }

    /// Loads and analyses the files that hold the class `qualified` and its
    /// enclosing packages; `None` if no library root has it.
    pub fn check_class(&mut self, qualified: &str) -> Option<CheckReport> {
        let source = self.try_locate_class(qualified)?;
        let mut report = CheckReport::default();
        let mut deepest = None;
        for file in source.files() {
            match self.load_library_file(file) {
                Ok(id) => {
                    report.add_modelica(id, &self.analysis());
                    deepest = Some(id);
                }
                Err(error) => report.load_errors.push(error),
            }
        }
        // The file that may hold the class was read; when the class is
        // nested inside it (`A/package.mo` holding `A.B`), it must really be
        // declared there, or the class does not exist.
        if let Some(id) = deepest
            && !source.nested.is_empty()
        {
            let analysis = self.analysis().file(id);
            let declared =
                analysis.has_syntax_errors() || declares_nested(&analysis.ast, &source.nested);
            if !declared {
                return None;
            }
        }
        Some(report)
    }
}

/// A consistent view of the inputs that computes results lazily.
#[derive(Clone)]
pub struct Analysis {
    db: Arc<SourceDb>,
    parses: Arc<HashMap<FileId, (u64, Parse)>>,
    cache: Arc<Mutex<Cache>>,
}

impl Analysis {
    pub fn db(&self) -> &SourceDb {
        &self.db
    }

    /// Parses and lowers `file`, or returns the cached result for its text
    /// (waiting for it when another snapshot is computing it).
    pub fn file(&self, file: FileId) -> Arc<FileAnalysis> {
        let source = self.db.file(file);
        // The result for the file's previous text, when it is replaced
        // (an edited buffer): its lowering is reused.
        let mut previous = None;
        let cell = {
            let mut cache = self.lock();
            match cache.get(&file) {
                Some(entry)
                    if entry.text_hash == source.text_hash()
                        && entry.place.as_ref() == source.place() =>
                {
                    Arc::clone(&entry.analysis)
                }
                _ => {
                    let cell = Arc::new(OnceLock::new());
                    let old = cache.insert(
                        file,
                        CacheEntry {
                            text_hash: source.text_hash(),
                            place: source.place().cloned(),
                            analysis: Arc::clone(&cell),
                        },
                    );
                    previous = old.map(|entry| entry.analysis);
                    cell
                }
            }
        };
        // The previous result, owned when no snapshot holds it any more
        // (usual: its items are then moved into the new AST, not cloned).
        let previous = previous.and_then(|cell| match Arc::try_unwrap(cell) {
            Ok(cell) => cell.into_inner().map(|analysis| {
                Arc::try_unwrap(analysis).map_or_else(Prior::Shared, |a| Prior::Owned(Box::new(a)))
            }),
            Err(cell) => cell.get().cloned().map(Prior::Shared),
        });
        // Computed without the map's lock: other files are analysed
        // meanwhile. A panic leaves the cell empty for the next caller.
        let analysis = cell.get_or_init(|| {
            let parse = self
                .parses
                .get(&file)
                .filter(|(hash, _)| *hash == source.text_hash())
                .map(|(_, parse)| parse.clone());
            Arc::new(analyze(file, source, parse, previous))
        });
        Arc::clone(analysis)
    }

    pub fn diagnostics(&self, file: FileId) -> Vec<Diagnostic> {
        self.file(file).diagnostics.clone()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Cache> {
        // A panic while holding the lock leaves the map itself intact.
        self.cache.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// A file's result for its previous text.
enum Prior {
    Owned(Box<FileAnalysis>),
    Shared(Arc<FileAnalysis>),
}

/// Parses (unless `parse` is given) and lowers `source`. A file whose
/// parse came from an editor (`parse` given) is lowered incrementally from
/// `previous`, its result for the text before the edit; any other goes
/// through `causa_lower::parse_and_lower` (the direct parser, tree-sitter
/// only where it gives up), which gives the same AST and diagnostics.
fn analyze(
    file: FileId,
    source: &SourceFile,
    parse: Option<Parse>,
    previous: Option<Prior>,
) -> FileAnalysis {
    let text = source.text();
    let (parse, ast, lower_diagnostics, incremental) = if let Some(parse) = parse {
        let (owned_ast, owned_record, shared) = match previous {
            Some(Prior::Owned(owned)) => {
                let FileAnalysis {
                    ast, incremental, ..
                } = *owned;
                (Some(ast), incremental, None)
            }
            Some(Prior::Shared(p)) => (None, None, Some(p)),
            None => (None, None, None),
        };
        let previous = if let (Some(ast), Some((text, reuse))) = (owned_ast, &owned_record) {
            Some(causa_lower::Previous {
                text,
                ast: std::borrow::Cow::Owned(ast),
                reuse,
            })
        } else {
            shared.as_ref().and_then(|p| {
                let (text, reuse) = p.incremental.as_ref()?;
                Some(causa_lower::Previous {
                    text,
                    ast: std::borrow::Cow::Borrowed(&p.ast),
                    reuse,
                })
            })
        };
        let (ast, diagnostics, reuse) = causa_lower::lower_incremental(&parse, text, previous);
        (
            Some(parse),
            ast,
            diagnostics,
            Some((Arc::clone(text), reuse)),
        )
    } else {
        let lowered = causa_lower::parse_and_lower(file, text);
        (lowered.parse, lowered.ast, lowered.diagnostics, None)
    };
    let mut diagnostics: Vec<Diagnostic> =
        source.encoding_diagnostic().cloned().into_iter().collect();
    if let Some(parse) = &parse {
        diagnostics.extend(parse.diagnostics.iter().cloned());
    }
    diagnostics.extend(lower_diagnostics);
    if let Some(place) = source.place() {
        diagnostics.extend(placement_diagnostics(file, place, &ast));
    }
    // Stable: diagnostics at one position keep the order phases gave them.
    diagnostics.sort_by_key(|d| d.span.map(|s| (s.start, s.end)));
    FileAnalysis {
        file,
        parse: parse.map_or_else(OnceLock::new, OnceLock::from),
        text: Arc::clone(text),
        ast,
        diagnostics,
        incremental,
    }
}

/// Checks that need the file's place in a library. This is the one function
/// that reads the AST for library placement.
fn placement_diagnostics(
    file: FileId,
    place: &LibraryPlace,
    def: &ast::StoredDefinition,
) -> Vec<Diagnostic> {
    // A file that lowered to no class has nothing to place (its syntax
    // errors say why).
    let Some(first_class) = def.classes.first() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    // MLS 13.4.1/13.4.2: a library file stores exactly one class, named as
    // the file (or, for `package.mo`, as its directory).
    let expected = place.simple_name();
    if def.classes.len() > 1 {
        let extra = &def.classes[1].class;
        out.push(
            Diagnostic::error(
                codes::EL003,
                format!(
                    "a library file stores one class, but this one stores {}",
                    def.classes.len()
                ),
                extra.name.span,
            )
            .with_label(first_class.class.name.span, "the file's class")
            .with_hint(format!("move `{}` into a file of its own", extra.name.name)),
        );
    }
    if first_class.class.name.name != expected {
        out.push(
            Diagnostic::error(
                codes::EL003,
                format!(
                    "the file must store class `{expected}`, but stores `{}`",
                    first_class.class.name.name
                ),
                first_class.class.name.span,
            )
            .with_hint(format!(
                "rename the class to `{expected}`, or the file to match the class"
            )),
        );
    }
    let insert_at = Span::new(
        file,
        first_class.class.span.range().start..first_class.class.span.range().start,
    );
    let within = def.within_name();
    out.extend(library::within_diagnostic(
        place,
        within.as_deref(),
        def.within.as_ref().map(|w| w.span),
        insert_at,
    ));
    out
}

/// Whether the file's class declares the classes `nested` (outermost first)
/// inside one another, in any of its public or protected sections.
fn declares_nested(def: &ast::StoredDefinition, nested: &[String]) -> bool {
    let Some(mut class) = def.classes.first().map(|c| &c.class) else {
        return false;
    };
    for name in nested {
        let ast::ClassBody::Long(long) = &class.body else {
            return false;
        };
        let comp = &long.composition;
        let sections = comp.sections.iter().filter_map(|s| match s {
            ast::Section::Public { elements, .. } | ast::Section::Protected { elements, .. } => {
                Some(elements)
            }
            _ => None,
        });
        let found = std::iter::once(&comp.elements)
            .chain(sections)
            .flatten()
            .find_map(|e| match e {
                ast::Element::Class(c) if c.class.name.name == *name => Some(&*c.class),
                _ => None,
            });
        match found {
            Some(inner) => class = inner,
            None => return false,
        }
    }
    true
}

/// The classes and components a `package.mo` declares in its package, in
/// every public and protected section: the names a `package.order` may list
/// (MLS 13.4.1.1).
fn declared_names(def: &ast::StoredDefinition) -> Vec<&str> {
    let mut names = Vec::new();
    for stored in &def.classes {
        let ast::ClassBody::Long(long) = &stored.class.body else {
            continue;
        };
        let comp = &long.composition;
        let sections = comp.sections.iter().filter_map(|s| match s {
            ast::Section::Public { elements, .. } | ast::Section::Protected { elements, .. } => {
                Some(elements)
            }
            _ => None,
        });
        for element in std::iter::once(&comp.elements).chain(sections).flatten() {
            match element {
                ast::Element::Class(c) => names.push(c.class.name.name.as_str()),
                ast::Element::Component(c) => {
                    names.extend(c.clause.components.iter().map(|d| d.name.name.as_str()));
                }
                ast::Element::Import(_) | ast::Element::Extends(_) => {}
            }
        }
    }
    names
}

/// What a checked file is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    Modelica,
    PackageOrder,
}

/// One file's share of a [`CheckReport`].
#[derive(Clone, Debug)]
pub struct CheckedFile {
    pub file: FileId,
    pub kind: FileKind,
    /// Diagnostics pointing into `file`, in source order.
    pub diagnostics: Vec<Diagnostic>,
}

/// The outcome of checking files: per-file diagnostics and files that could
/// not be read.
#[derive(Clone, Debug, Default)]
pub struct CheckReport {
    /// In check order, each file once.
    pub files: Vec<CheckedFile>,
    pub load_errors: Vec<LoadError>,
}

impl CheckReport {
    fn add_modelica(&mut self, file: FileId, analysis: &Analysis) {
        if self.contains(file) {
            return;
        }
        self.add(CheckedFile {
            file,
            kind: FileKind::Modelica,
            diagnostics: analysis.diagnostics(file),
        });
    }

    fn add(&mut self, checked: CheckedFile) {
        if !self.contains(checked.file) {
            self.files.push(checked);
        }
    }

    fn contains(&self, file: FileId) -> bool {
        self.files.iter().any(|checked| checked.file == file)
    }

    /// Appends `other`, skipping files already in `self`.
    pub fn merge(&mut self, other: CheckReport) {
        for checked in other.files {
            self.add(checked);
        }
        for error in other.load_errors {
            if !self.load_errors.contains(&error) {
                self.load_errors.push(error);
            }
        }
    }

    /// The number of Modelica files checked.
    pub fn modelica_file_count(&self) -> usize {
        self.files
            .iter()
            .filter(|checked| checked.kind == FileKind::Modelica)
            .count()
    }

    /// Every diagnostic with a source location, file by file.
    pub fn diagnostics(&self) -> impl Iterator<Item = &Diagnostic> {
        self.files.iter().flat_map(|checked| &checked.diagnostics)
    }

    pub fn count(&self, severity: Severity) -> usize {
        let load_errors = if severity == Severity::Error {
            self.load_errors.len()
        } else {
            0
        };
        load_errors
            + self
                .diagnostics()
                .filter(|d| d.severity == severity)
                .count()
    }

    /// Whether any error was found (files that could not be read included).
    pub fn has_errors(&self) -> bool {
        self.count(Severity::Error) > 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FsLoader;
    use causa_base::codes;

    fn fixtures() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../test-fixtures/lib")
    }

    fn host() -> AnalysisHost {
        let mut roots = LibraryRoots::new();
        roots.add_dir(&FsLoader, &fixtures()).expect("fixture root");
        AnalysisHost::new(Arc::new(FsLoader), roots)
    }

    #[test]
    fn a_file_without_an_editor_parse_gets_its_tree_on_first_use() {
        let mut host = host();
        let mut change = Change::new();
        change.set_file_text("clean.mo", "model M Real x; end M;");
        change.set_file_text("broken.mo", "model M Real x end M;");
        host.apply_change(change);
        let analysis = host.analysis();
        let id = |p: &str| host.db().try_file_id(Path::new(p)).expect("file");
        // Read by the direct parser: no tree yet, and none needed to say
        // there is no syntax error.
        let clean = analysis.file(id("clean.mo"));
        assert!(clean.parse.get().is_none());
        assert!(!clean.has_syntax_errors());
        let text = "model M Real x; end M;";
        let fresh = causa_syntax::parse(clean.file, text);
        assert_eq!(
            clean.parse().tree.root_node().to_sexp(),
            fresh.tree.root_node().to_sexp()
        );
        assert!(clean.parse.get().is_some());
        assert_eq!(clean.ast, causa_lower::lower(&fresh, text).0);
        // A syntax error: the fallback's tree is kept.
        let broken = analysis.file(id("broken.mo"));
        assert!(broken.parse.get().is_some());
        assert!(broken.has_syntax_errors());
        assert!(
            broken
                .diagnostics
                .iter()
                .any(|d| d.code == codes::EP002 || d.code == codes::EP001)
        );
    }

    #[test]
    fn results_are_cached_by_text_hash() {
        let mut host = host();
        let mut change = Change::new();
        change.set_file_text("scratch.mo", "model M end M;");
        host.apply_change(change);
        let file = host
            .db()
            .try_file_id(Path::new("scratch.mo"))
            .expect("file");

        let before = host.analysis();
        let first = before.file(file);
        assert!(Arc::ptr_eq(&first, &host.analysis().file(file)));

        let mut change = Change::new();
        change.set_file_text("scratch.mo", "model M Real x; end M;");
        host.apply_change(change);
        let second = host.analysis().file(file);
        assert!(!Arc::ptr_eq(&first, &second));
        // The old snapshot still sees the old text.
        assert_eq!(&**before.db().text(file), "model M end M;");

        // Back to the first text: same hash, recomputed once, then cached.
        let mut change = Change::new();
        change.set_file_text("scratch.mo", "model M end M;");
        host.apply_change(change);
        let third = host.analysis().file(file);
        assert!(Arc::ptr_eq(&third, &host.analysis().file(file)));
    }

    #[test]
    fn an_edited_buffer_is_lowered_incrementally_to_the_full_result() {
        let mut host = host();
        let body: String = (0..200)
            .map(|i| format!("  Real x{i}(start = {i}) \"state {i}\";\n"))
            .collect();
        let mut text = format!("model Big\n{body}equation\n  der(x0) = -x0;\nend Big;\n");
        let mut parse = causa_syntax::parse(FileId(0), &text);
        let mut change = Change::new();
        change.set_file_text_parsed("big.mo", text.as_str(), parse.clone());
        host.apply_change(change);
        let file = host.db().try_file_id(Path::new("big.mo")).expect("file");
        let mut held = None;
        for (k, (at, insert)) in [(30, "q"), (400, " "), (12, ";"), (900, "x")]
            .into_iter()
            .enumerate()
        {
            let first = host.analysis().file(file);
            // Every other edit, a snapshot still holds the old result (its
            // items are cloned, not moved).
            held = (k % 2 == 1).then_some(first);
            let edit = causa_syntax::TextEdit {
                start: at,
                old_end: at,
                new_text: insert.into(),
            };
            text = parse.edit(&text, &edit);
            parse = parse.reparse(&text);
            let mut change = Change::new();
            change.set_file_text_parsed("big.mo", text.as_str(), parse.clone());
            host.apply_change(change);
            let analysis = host.analysis().file(file);
            let (ast, diagnostics) = causa_lower::lower(&parse, &text);
            assert_eq!(analysis.ast, ast, "edit {k}");
            let mut want: Vec<Diagnostic> = parse.diagnostics.clone();
            want.extend(diagnostics);
            want.sort_by_key(|d| d.span.map(|s| (s.start, s.end)));
            assert_eq!(analysis.diagnostics, want, "edit {k}");
            let (_, reuse) = analysis.incremental.as_ref().expect("recorded");
            assert!(reuse.reused() > 150, "edit {k}: {} reused", reuse.reused());
        }
        drop(held);
    }

    #[test]
    fn snapshots_asking_for_one_text_at_once_share_one_result() {
        let mut host = host();
        let body: String = (0..2000).map(|i| format!("  Real x{i} = {i};\n")).collect();
        let mut change = Change::new();
        change.set_file_text("big.mo", format!("model Big\n{body}end Big;\n"));
        host.apply_change(change);
        let file = host.db().try_file_id(Path::new("big.mo")).expect("file");
        let results: Vec<Arc<FileAnalysis>> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..4)
                .map(|_| {
                    let analysis = host.analysis();
                    scope.spawn(move || analysis.file(file))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("no panic"))
                .collect()
        });
        // Lowered once: every caller got the same result.
        for r in &results {
            assert!(Arc::ptr_eq(r, &results[0]));
        }
    }

    #[test]
    #[allow(
        clippy::disallowed_methods,
        reason = "the test changes files on disk behind the loader's back"
    )]
    fn files_changed_on_disk_are_read_again_unless_an_editor_holds_them() {
        let dir = std::env::temp_dir().join(format!("causa-refresh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("D.mo");
        std::fs::write(&path, "model D end D;").expect("write");
        let mut host = host();
        let file = host.load_file(&path).expect("load");
        assert!(!host.refresh_from_disk(&path), "unchanged");
        std::fs::write(&path, "model D Real x; end D;").expect("write");
        assert!(host.refresh_from_disk(&path));
        assert_eq!(&**host.db().text(file), "model D Real x; end D;");
        std::fs::remove_file(&path).expect("delete");
        assert!(host.refresh_from_disk(&path));
        assert_eq!(&**host.db().text(file), "");
        assert!(!host.refresh_from_disk(&dir.join("Unknown.mo")));
        // An open buffer wins over the disk.
        let mut change = Change::new();
        change.set_file_text(&path, "model D Real y; end D;");
        host.apply_change(change);
        std::fs::write(&path, "model D end D;").expect("write");
        assert!(!host.refresh_from_disk(&path));
        assert_eq!(&**host.db().text(file), "model D Real y; end D;");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn files_a_fork_loads_are_adopted_when_the_host_did_not_grow() {
        let mut host = host();
        let base = host.db().len();
        let mut fork = host.fork();
        let file = fork.load_file(&fixtures().join("Solo.mo")).expect("load");
        assert!(host.adopt_files(&fork, base));
        assert_eq!(host.db().path(file), fork.db().path(file));
        assert!(host.analysis().file(file).diagnostics.is_empty());

        let base = host.db().len();
        let mut fork = host.fork();
        fork.load_file(&fixtures().join("MiniLib/package.mo"))
            .expect("load");
        host.load_file(&fixtures().join("MiniLib/Sub/A.mo"))
            .expect("load");
        assert!(!host.adopt_files(&fork, base), "both registered a file");
    }

    #[test]
    fn snapshots_are_shared_across_threads() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<AnalysisHost>();
        assert_send_sync::<Analysis>();

        let mut host = host();
        let mut change = Change::new();
        change.set_file_text("a.mo", "model A end A;");
        change.set_file_text("b.mo", "model B Real x end B;");
        host.apply_change(change);
        let files: Vec<FileId> = host.db().files().collect();
        let analysis = host.analysis();
        let results: Vec<Arc<FileAnalysis>> = std::thread::scope(|scope| {
            let handles: Vec<_> = files
                .iter()
                .map(|&file| {
                    let analysis = analysis.clone();
                    scope.spawn(move || analysis.file(file))
                })
                .collect();
            handles
                .into_iter()
                .map(|handle| handle.join().expect("no panic"))
                .collect()
        });
        assert!(results[0].diagnostics.is_empty());
        assert!(!results[1].diagnostics.is_empty(), "missing `;` after `x`");
        assert!(Arc::ptr_eq(&results[1], &host.analysis().file(files[1])));
    }

    #[test]
    fn editor_text_wins_over_the_disk_until_closed() {
        let mut host = host();
        let path = fixtures().join("Solo.mo");
        let mut change = Change::new();
        change.set_file_text(path.clone(), "package Solo end Solo;");
        host.apply_change(change);
        let file = host.load_file(&path).expect("load");
        assert_eq!(&**host.db().text(file), "package Solo end Solo;");

        let mut change = Change::new();
        change.close_file(path.clone());
        host.apply_change(change);
        let again = host.load_file(&path).expect("load");
        assert_eq!(again, file);
        assert!(host.db().text(file).contains("model Part"));
    }

    #[test]
    fn non_utf8_files_are_still_analysed_with_ep005() {
        let mut host = host();
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../test-fixtures/cli/not-utf8.mo");
        let report = host.check_paths(&[path]);
        assert_eq!(report.modelica_file_count(), 1);
        let codes: Vec<_> = report.diagnostics().map(|d| d.code).collect();
        assert!(codes.contains(&codes::EP005), "{codes:?}");
        assert!(report.has_errors());
    }

    #[test]
    fn unreadable_files_become_el001() {
        let mut host = host();
        let report = host.check_paths(&[fixtures().join("absent.mo")]);
        assert_eq!(report.modelica_file_count(), 0);
        assert_eq!(report.load_errors.len(), 1);
        assert_eq!(report.load_errors[0].diagnostic.code, codes::EL001);
        assert!(report.has_errors());
    }

    #[test]
    fn checking_a_library_reads_every_file_and_its_package_order() {
        let mut host = host();
        let package = host
            .roots()
            .try_find_top_level(&FsLoader, "MiniLib")
            .expect("MiniLib");
        let report = host.check_library(&package);
        assert_eq!(report.modelica_file_count(), 6);
        assert!(report.load_errors.is_empty());
        let warnings: Vec<&Diagnostic> = report
            .diagnostics()
            .filter(|d| d.code == codes::WL001)
            .collect();
        // `Constants` is declared in package.mo; only `Missing` is reported.
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        let span = warnings[0].span.expect("span");
        assert!(host.db().path(span.file).ends_with("MiniLib/package.order"));
        assert_eq!(&host.db().text(span.file)[span.range()], "Missing");

        let others: Vec<&Diagnostic> = report
            .diagnostics()
            .filter(|d| d.code != codes::WL001)
            .collect();
        assert!(
            others.is_empty(),
            "the fixtures are valid Modelica: {others:?}"
        );

        // Every library file knows the class it stores.
        let places: Vec<&str> = report
            .files
            .iter()
            .filter(|f| f.kind == FileKind::Modelica)
            .map(|f| host.db().file(f.file).place().expect("place").class_name())
            .collect();
        assert_eq!(places[..2], ["MiniLib", "MiniLib.Sub"]);
    }

    #[test]
    fn within_clauses_are_checked_against_the_library_layout() {
        let mut host = host();
        let path = fixtures().join("MiniLib/Sub/A.mo");
        let mut change = Change::new();
        change.set_file_text(path.clone(), "within MiniLib;\nmodel A\nend A;\n");
        host.apply_change(change);
        let report = host.check_class("MiniLib.Sub.A").expect("found");
        let el002: Vec<&Diagnostic> = report
            .diagnostics()
            .filter(|d| d.code == codes::EL002)
            .collect();
        assert_eq!(el002.len(), 1, "{el002:?}");
        let span = el002[0].span.expect("span");
        assert_eq!(
            host.db().path(span.file),
            host.db().path(report.files[2].file)
        );
        assert_eq!(&host.db().text(span.file)[span.range()], "within MiniLib;");

        // The same text outside a library is fine: nothing to compare with.
        let mut change = Change::new();
        change.set_file_text("elsewhere/A.mo", "within MiniLib;\nmodel A\nend A;\n");
        host.apply_change(change);
        let report = host.check_paths(&["elsewhere/A.mo".into()]);
        assert_eq!(report.diagnostics().count(), 0);
    }

    #[test]
    fn checking_a_class_loads_its_enclosing_packages() {
        let mut host = host();
        let report = host.check_class("MiniLib.Sub.A").expect("found");
        let paths: Vec<&Path> = report
            .files
            .iter()
            .map(|f| host.db().path(f.file))
            .collect();
        assert_eq!(paths.len(), 3);
        assert!(paths[2].ends_with("MiniLib/Sub/A.mo"));
        assert!(host.check_class("Nowhere.A").is_none());
        // `MiniLib/package.mo` could hold `MiniLib.Nope`, but does not.
        assert!(host.check_class("MiniLib.Nope").is_none());
        assert!(host.check_class("MiniLib.Constants").is_some());
    }

    #[test]
    fn a_library_file_stores_one_class_named_after_it() {
        let mut roots = LibraryRoots::new();
        let root = fixtures()
            .parent()
            .expect("test-fixtures")
            .join("lib-errors");
        roots.add_dir(&FsLoader, &root).expect("fixture root");
        let mut host = AnalysisHost::new(Arc::new(FsLoader), roots);
        let package = host
            .roots()
            .try_find_top_level(host.loader(), "Misplaced")
            .expect("Misplaced is a package");
        let report = host.check_library(&package);
        let messages: Vec<String> = report
            .diagnostics()
            .filter(|d| d.code == codes::EL003)
            .map(|d| d.message.clone())
            .collect();
        assert_eq!(
            messages,
            [
                "the file must store class `Wrong`, but stores `Other`",
                "a library file stores one class, but this one stores 2",
            ]
        );
    }

    #[test]
    fn package_order_names_are_the_declared_classes_and_constants() {
        let text = "package P\n  constant Real c = 1;\n  model M end M;\nprotected\n  record R end R;\nequation\nend P;";
        let parse = causa_syntax::parse(FileId(0), text);
        let (ast, _) = causa_lower::lower(&parse, text);
        assert_eq!(declared_names(&ast), ["c", "M", "R"]);
    }
}
