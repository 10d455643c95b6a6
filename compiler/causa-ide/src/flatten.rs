//! Flattening in the session: [`Flattener`] feeds `causa_flatten::flatten`
//! with classes loaded lazily by qualified name (library roots first
//! located with `LibraryRoots::try_locate_class`, then parsed and lowered
//! through the [`Analysis`](crate::Analysis) cache) and caches each model's
//! result until one of the files it read changes.
//!
//! Invariant: phases never call each other; this module chains parse/lower
//! (through `Analysis::file`) and flatten.

use crate::host::{AnalysisHost, FileAnalysis};
use causa_base::{Diagnostic, FileId};
use causa_flatten::{ClassLibrary, Config, SharedFile};
use causa_ir::solve::ExtValue;
use causa_ir::{ast, flat};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::sync::Arc;

impl AsRef<ast::StoredDefinition> for FileAnalysis {
    fn as_ref(&self) -> &ast::StoredDefinition {
        &self.ast
    }
}

/// The outcome of flattening one model.
#[derive(Debug)]
pub struct FlatResult {
    /// `None` when the model was not found.
    pub model: Option<flat::Model>,
    pub diagnostics: Vec<Diagnostic>,
    /// The files the flattening read, with their text hashes.
    pub files: Vec<(FileId, u64)>,
}

impl FlatResult {
    pub fn has_errors(&self) -> bool {
        self.model.is_none() || self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Flattens models by qualified name and caches the results per model.
#[derive(Default)]
pub struct Flattener {
    cache: HashMap<String, Arc<FlatResult>>,
    /// Standalone files (outside any library) whose top-level classes are
    /// visible by name, searched before the library roots.
    standalone: Vec<FileId>,
    pub config: Config,
}

impl Flattener {
    pub fn new() -> Flattener {
        Flattener::default()
    }

    /// Makes the top-level classes of `file` visible to lookup.
    pub fn add_standalone(&mut self, file: FileId) {
        if !self.standalone.contains(&file) {
            self.standalone.push(file);
            self.cache.clear();
        }
    }

    /// Forgets every cached result (their file ids belong to a session
    /// whose files were dropped).
    pub fn clear_cache(&mut self) {
        self.cache.clear();
    }

    /// The unbound top-level inputs of the class `name`, inherited ones
    /// included (see `causa_flatten::unbound_inputs`).
    pub fn unbound_inputs(&mut self, host: &mut AnalysisHost, name: &str) -> Option<Vec<String>> {
        // Structural parameters may read files (MAT matrix sizes): inside
        // the library roots only, and never written (DESIGN.md, Trust).
        let files = crate::table_files::LoaderFiles::for_session(host, None);
        let library = SessionLibrary {
            files,
            host: RefCell::new(host),
            standalone: &self.standalone,
            read: RefCell::new(Vec::new()),
            interrupt: &|| false,
            interrupted: Cell::new(false),
        };
        causa_flatten::unbound_inputs(&library, name)
    }

    /// Flattens the model `name` (a qualified class name), or returns the
    /// cached result if none of the files it read has changed.
    pub fn flatten(&mut self, host: &mut AnalysisHost, name: &str) -> Arc<FlatResult> {
        self.flatten_interruptible(host, name, &|| false)
            .unwrap_or_else(|| unreachable!("never interrupted"))
    }

    /// Like [`flatten`](Self::flatten), asking `interrupt` before each
    /// class it loads: once it says yes, every further load fails, so the
    /// flattener finishes quickly, and the result is dropped (not cached):
    /// `None`. An editor interrupts work a newer edit made stale.
    pub fn flatten_interruptible(
        &mut self,
        host: &mut AnalysisHost,
        name: &str,
        interrupt: &dyn Fn() -> bool,
    ) -> Option<Arc<FlatResult>> {
        if let Some(cached) = self.cache.get(name)
            && cached
                .files
                .iter()
                .all(|&(file, hash)| host.db().file(file).text_hash() == hash)
        {
            return Some(Arc::clone(cached));
        }
        // Structural parameters may read files (MAT matrix sizes): inside
        // the library roots only, and never written (DESIGN.md, Trust).
        let files = crate::table_files::LoaderFiles::for_session(host, None);
        let library = SessionLibrary {
            files,
            host: RefCell::new(host),
            standalone: &self.standalone,
            read: RefCell::new(Vec::new()),
            interrupt,
            interrupted: Cell::new(false),
        };
        let (model, diagnostics) = causa_flatten::flatten(&library, name, &self.config);
        if library.interrupted.get() {
            return None;
        }
        let read = library.read.into_inner();
        let host = library.host.into_inner();
        let files = read
            .into_iter()
            .map(|file| (file, host.db().file(file).text_hash()))
            .collect();
        let result = Arc::new(FlatResult {
            model,
            diagnostics,
            files,
        });
        self.cache.insert(name.to_owned(), Arc::clone(&result));
        Some(result)
    }
}

struct SessionLibrary<'h> {
    files: crate::table_files::LoaderFiles,
    host: RefCell<&'h mut AnalysisHost>,
    standalone: &'h [FileId],
    read: RefCell<Vec<FileId>>,
    interrupt: &'h dyn Fn() -> bool,
    interrupted: Cell<bool>,
}

impl ClassLibrary for SessionLibrary<'_> {
    fn try_load_class(&self, qualified: &str) -> Option<SharedFile> {
        if self.interrupted.get() || (self.interrupt)() {
            self.interrupted.set(true);
            return None;
        }
        let mut host = self.host.borrow_mut();
        if !qualified.contains('.') {
            for &file in self.standalone {
                let analysis = host.analysis().file(file);
                if analysis.ast.class_names().any(|n| n == qualified) {
                    self.read.borrow_mut().push(file);
                    return Some(analysis);
                }
            }
        }
        let source = host.try_locate_class(qualified)?;
        if !source.nested.is_empty() {
            return None;
        }
        let file = host.load_library_file(&source.file).ok()?;
        self.read.borrow_mut().push(file);
        let analysis = host.analysis().file(file);
        Some(analysis)
    }

    fn call_external(
        &self,
        name: &str,
        args: &mut [ExtValue],
    ) -> Option<Result<Option<ExtValue>, String>> {
        use causa_extfun as ext;
        // Pure functions, and the impure ones that only read files (MLS
        // 12.3: in a parameter's binding they run once, before simulation).
        let runs = (ext::is_known(name) || ext::only_reads_files(name))
            && !ext::is_impure(name)
            && !ext::is_constructor(name);
        if !runs {
            return None;
        }
        let mut values: Vec<ext::Value> = args.iter().map(to_ext).collect();
        let r = ext::call_with_files(name, &mut values, &ext::Objects::new(), &self.files);
        for (a, v) in args.iter_mut().zip(values) {
            *a = from_ext(v);
        }
        Some(r.map(|o| o.map(from_ext)))
    }

    fn resolve_uri(&self, uri: &str) -> Option<String> {
        causa_extfun::Files::resolve_uri(&self.files, uri).ok()
    }
}

fn to_ext(v: &ExtValue) -> causa_extfun::Value {
    use causa_extfun::Value as V;
    match v {
        ExtValue::Real(x) => V::Real(*x),
        ExtValue::Integer(i) => V::Integer(*i),
        ExtValue::Boolean(b) => V::Boolean(*b),
        ExtValue::String(s) => V::String(s.clone()),
        ExtValue::Array { dims, data } => V::Array {
            dims: dims.clone(),
            data: data.clone(),
        },
    }
}

fn from_ext(v: causa_extfun::Value) -> ExtValue {
    use causa_extfun::Value as V;
    match v {
        V::Real(x) => ExtValue::Real(x),
        V::Integer(i) => ExtValue::Integer(i),
        V::Boolean(b) => ExtValue::Boolean(b),
        V::String(s) => ExtValue::String(s),
        V::Array { dims, data } => ExtValue::Array { dims, data },
    }
}
