//! Library roots and the mapping of packages to the file system.
//!
//! - MLS 13.3 (MODELICAPATH): top-level names are searched in an ordered list
//!   of library roots; once `A` is found in a root, the rest of `A.B.C` is
//!   looked up inside it and no later root is tried.
//! - MLS 13.4.1 (directory hierarchy mapping): a directory `A/` holding
//!   `package.mo` defines package `A`; its sub-entities `B.mo` and `B/` (with
//!   `package.mo`) define `A.B`; `package.order` fixes their order.
//! - MLS 13.4.2 (single file mapping): `A.mo` defines `A` and everything
//!   nested in it.
//! - MLS 13.4.3 (the within clause): a non-top-level file starts with
//!   `within` naming its enclosing class.
//! - MLS 18.8.2 (mapping of versions to the file system): a top-level
//!   package may also be stored as `A X.Y.Z/` or `A X.Y.Z.mo`.
//!
//! Everything here works from directory listings and existence tests only.
//! No `.mo` file is read, so putting a large library on the path costs
//! nothing until a class of it is asked for (DESIGN.md, "Libraries").

use crate::loader::{EntryKind, Loader};
use crate::source_db::SourceDb;
use causa_base::{Diagnostic, FileId, Span, codes};
use std::cmp::Ordering;
use std::collections::HashSet;
use std::ffi::OsStr;
use std::fmt;
use std::io;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Package directories nested deeper than this are not walked (a symlink
/// loop would otherwise never end).
const MAX_PACKAGE_DEPTH: usize = 64;

/// A file or directory that could not be read, as an `EL001` diagnostic.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadError {
    pub path: PathBuf,
    /// `EL001`, with no span: the problem is the path itself. Boxed to keep
    /// `Result<_, LoadError>` small.
    pub diagnostic: Box<Diagnostic>,
}

impl LoadError {
    pub fn new(path: &Path, message: impl fmt::Display) -> LoadError {
        LoadError {
            path: path.to_owned(),
            diagnostic: Box::new(Diagnostic::new(
                codes::EL001,
                causa_base::Severity::Error,
                format!("cannot read `{}`: {message}", path.display()),
                None,
            )),
        }
    }

    pub fn io(path: &Path, error: &io::Error) -> LoadError {
        LoadError::new(path, error)
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.diagnostic.message)
    }
}

/// Where a file sits in a library: the qualified name of the class it stores.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct LibraryPlace {
    class_name: String,
}

impl LibraryPlace {
    pub fn new(class_name: impl Into<String>) -> LibraryPlace {
        LibraryPlace {
            class_name: class_name.into(),
        }
    }

    /// The qualified name of the class the file defines, e.g. `A.B.C`.
    pub fn class_name(&self) -> &str {
        &self.class_name
    }

    /// The simple name of that class, e.g. `C`.
    pub fn simple_name(&self) -> &str {
        self.class_name
            .rsplit_once('.')
            .map_or(self.class_name.as_str(), |(_, name)| name)
    }

    /// What the file's `within` clause must name: the enclosing class
    /// (`A.B` for `A.B.C`), or `None` for a top-level class (MLS 13.4.3).
    pub fn expected_within(&self) -> Option<&str> {
        self.class_name.rsplit_once('.').map(|(prefix, _)| prefix)
    }

    fn child(&self, name: &str) -> LibraryPlace {
        LibraryPlace::new(format!("{}.{name}", self.class_name))
    }
}

/// How a package is stored (MLS 13.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Storage {
    /// A directory holding `package.mo` (MLS 13.4.1).
    Directory,
    /// One `.mo` file (MLS 13.4.2).
    File,
}

/// A top-level package found in a library root. Finding one reads nothing
/// but the root's directory listing.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct TopLevelPackage {
    pub name: String,
    /// `4.1.0` for `Modelica 4.1.0/` (MLS 18.8.2).
    pub version: Option<String>,
    /// The package directory, or the `.mo` file.
    pub path: PathBuf,
    pub storage: Storage,
}

impl TopLevelPackage {
    /// The file that defines the package itself: `package.mo` or the `.mo` file.
    pub fn file(&self) -> PathBuf {
        match self.storage {
            Storage::Directory => self.path.join("package.mo"),
            Storage::File => self.path.clone(),
        }
    }

    pub fn place(&self) -> LibraryPlace {
        LibraryPlace::new(self.name.clone())
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum RootEntry {
    /// A directory holding top-level packages (MLS 13.3).
    Root(PathBuf),
    /// A package directory named directly, e.g. `--lib path/to/MiniLib`.
    Package(TopLevelPackage),
}

/// The ordered list of places top-level names are searched in: explicit
/// directories first (in the order given), then `MODELICAPATH` entries.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LibraryRoots {
    entries: Vec<RootEntry>,
}

impl LibraryRoots {
    pub fn new() -> LibraryRoots {
        LibraryRoots::default()
    }

    /// Adds a directory named by the user (`--lib DIR`, a workspace setting).
    /// A directory holding `package.mo` is taken as that one package (its
    /// parent is not searched); any other directory is a library root.
    pub fn add_dir(&mut self, loader: &dyn Loader, dir: &Path) -> Result<(), LoadError> {
        let entry = match package_dir_if_present(loader, dir) {
            Some(package) => RootEntry::Package(package),
            None => match loader.entry_kind(dir) {
                Some(EntryKind::Dir) => RootEntry::Root(dir.to_owned()),
                Some(EntryKind::File) => return Err(LoadError::new(dir, "not a directory")),
                None => return Err(LoadError::new(dir, "no such directory")),
            },
        };
        if !self.entries.contains(&entry) {
            self.entries.push(entry);
        }
        Ok(())
    }

    /// Appends the roots of a `MODELICAPATH` value (separated by `:`, or `;`
    /// on Windows, as the platform's `PATH` is; MLS 13.3). Empty entries are
    /// skipped; roots that do not exist simply hold no packages.
    pub fn add_modelicapath(&mut self, value: &OsStr) {
        for dir in std::env::split_paths(value) {
            if dir.as_os_str().is_empty() {
                continue;
            }
            let entry = RootEntry::Root(dir);
            if !self.entries.contains(&entry) {
                self.entries.push(entry);
            }
        }
    }

    /// The directories searched, in order (package directories included).
    pub fn dirs(&self) -> impl Iterator<Item = &Path> {
        self.entries.iter().map(|entry| match entry {
            RootEntry::Root(dir) => dir.as_path(),
            RootEntry::Package(package) => package.path.as_path(),
        })
    }

    /// Every top-level package on the path, one per name: the first root
    /// that has a name wins (MLS 13.3). Unreadable roots hold no packages.
    pub fn top_level_packages(&self, loader: &dyn Loader) -> Vec<TopLevelPackage> {
        let mut seen = HashSet::new();
        let mut packages = Vec::new();
        for entry in &self.entries {
            let found = match entry {
                RootEntry::Root(dir) => packages_in_root(loader, dir).unwrap_or_default(),
                RootEntry::Package(package) => vec![package.clone()],
            };
            for package in found {
                if seen.insert(package.name.clone()) {
                    packages.push(package);
                }
            }
        }
        packages
    }

    /// The top-level package `name`, from the first root that has it.
    pub fn try_find_top_level(&self, loader: &dyn Loader, name: &str) -> Option<TopLevelPackage> {
        self.entries.iter().find_map(|entry| match entry {
            RootEntry::Root(dir) => find_in_root(loader, dir, name),
            RootEntry::Package(package) => (package.name == name).then(|| package.clone()),
        })
    }

    /// The file that may define the class `qualified` (e.g. `A.B.C`), found
    /// by existence tests alone (MLS 13.3, 13.4.1, 13.4.2):
    ///
    /// - `A/B/C/package.mo` or `A/B/C.mo` define it themselves;
    /// - otherwise it may be nested in the deepest file that exists on the
    ///   way, e.g. inside `A/B.mo` or `A/B/package.mo`.
    ///
    /// `None` if the name is malformed or no root holds its first part.
    /// Whether a nested class really exists is only known once that file is
    /// parsed.
    pub fn try_locate_class(&self, loader: &dyn Loader, qualified: &str) -> Option<ClassSource> {
        let parts: Vec<&str> = qualified.split('.').collect();
        if !parts.iter().all(|part| is_ident(part)) {
            return None;
        }
        let top = self.try_find_top_level(loader, parts[0])?;
        let mut place = top.place();
        if top.storage == Storage::File {
            return Some(ClassSource {
                enclosing: Vec::new(),
                file: LibraryFile {
                    path: top.path,
                    place,
                },
                nested: parts[1..].iter().map(|&s| s.to_owned()).collect(),
            });
        }
        let mut dir = top.path;
        let mut enclosing = Vec::new();
        for (i, &name) in parts.iter().enumerate().skip(1) {
            let sub_dir = dir.join(name);
            let sub_file = dir.join(format!("{name}.mo"));
            let here = LibraryFile {
                path: dir.join("package.mo"),
                place: place.clone(),
            };
            if loader.is_file(&sub_dir.join("package.mo")) {
                enclosing.push(here);
                dir = sub_dir;
                place = place.child(name);
            } else if loader.is_file(&sub_file) {
                enclosing.push(here);
                return Some(ClassSource {
                    enclosing,
                    file: LibraryFile {
                        path: sub_file,
                        place: place.child(name),
                    },
                    nested: parts[i + 1..].iter().map(|&s| s.to_owned()).collect(),
                });
            } else {
                return Some(ClassSource {
                    enclosing,
                    file: here,
                    nested: parts[i..].iter().map(|&s| s.to_owned()).collect(),
                });
            }
        }
        Some(ClassSource {
            enclosing,
            file: LibraryFile {
                path: dir.join("package.mo"),
                place,
            },
            nested: Vec::new(),
        })
    }
}

/// Where a class may be defined, from [`LibraryRoots::try_locate_class`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ClassSource {
    /// The `package.mo` of every enclosing package stored as a directory,
    /// outermost first. Lookup inside the class needs them too (MLS 5.3).
    pub enclosing: Vec<LibraryFile>,
    /// The deepest file on the class's path.
    pub file: LibraryFile,
    /// The names from `file`'s class down to the requested one; empty when
    /// `file` stores the class itself.
    pub nested: Vec<String>,
}

impl ClassSource {
    /// `enclosing` then `file`: every file to load for the class.
    pub fn files(&self) -> impl Iterator<Item = &LibraryFile> {
        self.enclosing.iter().chain(std::iter::once(&self.file))
    }
}

/// One file of a library and the class it must define.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct LibraryFile {
    pub path: PathBuf,
    pub place: LibraryPlace,
}

/// A `package.order` line that names no file or directory. It may still be
/// a class or constant defined in `package.mo` (MLS 13.4.1), which only
/// parsing can tell.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OrderEntry {
    pub name: String,
    /// The name on its line in `package.order`.
    pub span: Span,
}

/// A `package.order` that was read while walking a library.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PackageOrder {
    /// `package.order` itself, registered in the [`SourceDb`].
    pub order_file: FileId,
    /// The `package.mo` beside it.
    pub package_file: PathBuf,
    pub not_on_disk: Vec<OrderEntry>,
}

/// Every file of one library, from [`list_library_files`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LibraryListing {
    /// In load order: each `package.mo` first, then its sub-entities in
    /// `package.order` order, then the unlisted ones by name.
    pub files: Vec<LibraryFile>,
    pub orders: Vec<PackageOrder>,
    pub errors: Vec<LoadError>,
}

/// The top-level packages of one root, sorted by name, one per name. When a
/// name is stored several ways, a plain `A/` beats `A.mo` (MLS 13.4.1 forbids
/// both), and either beats versioned copies, of which the highest version
/// wins (MLS 18.8.2 leaves the choice to the tool).
pub fn packages_in_root(loader: &dyn Loader, root: &Path) -> io::Result<Vec<TopLevelPackage>> {
    let mut candidates: Vec<TopLevelPackage> = Vec::new();
    for entry in loader.list_dir(root)? {
        let path = root.join(&entry.name);
        let candidate = match entry.kind {
            EntryKind::Dir => package_dir_if_present(loader, &path),
            EntryKind::File => package_file_if_named(&path),
        };
        candidates.extend(candidate);
    }
    candidates.sort_by(|a, b| a.name.cmp(&b.name).then_with(|| preference(a, b)));
    candidates.dedup_by(|later, first| later.name == first.name);
    Ok(candidates)
}

/// The packages `--lib DIR` names: `DIR` itself if it holds `package.mo`,
/// otherwise the top-level packages of the root `DIR`.
pub fn packages_in_dir(loader: &dyn Loader, dir: &Path) -> Result<Vec<TopLevelPackage>, LoadError> {
    if let Some(package) = package_dir_if_present(loader, dir) {
        return Ok(vec![package]);
    }
    packages_in_root(loader, dir).map_err(|error| LoadError::io(dir, &error))
}

fn find_in_root(loader: &dyn Loader, root: &Path, name: &str) -> Option<TopLevelPackage> {
    // The common, unversioned case needs no listing of the root.
    if let Some(package) = package_dir_if_present(loader, &root.join(name)) {
        return Some(package);
    }
    let file = root.join(format!("{name}.mo"));
    if loader.is_file(&file) {
        return package_file_if_named(&file);
    }
    let packages = packages_in_root(loader, root).ok()?;
    packages.into_iter().find(|package| package.name == name)
}

/// Orders two candidates for the same name, preferred first.
fn preference(a: &TopLevelPackage, b: &TopLevelPackage) -> Ordering {
    match (&a.version, &b.version) {
        (None, None) => match (a.storage, b.storage) {
            (Storage::Directory, Storage::File) => Ordering::Less,
            (Storage::File, Storage::Directory) => Ordering::Greater,
            _ => Ordering::Equal,
        },
        (None, Some(_)) => Ordering::Less,
        (Some(_), None) => Ordering::Greater,
        (Some(va), Some(vb)) => {
            compare_versions(vb, va).then_with(|| preference(&unversioned(a), &unversioned(b)))
        }
    }
}

fn unversioned(package: &TopLevelPackage) -> TopLevelPackage {
    TopLevelPackage {
        version: None,
        ..package.clone()
    }
}

/// Compares dotted versions component by component, numerically where both
/// components are numbers (`4.10.0` > `4.9.1`).
fn compare_versions(a: &str, b: &str) -> Ordering {
    let mut left = a.split('.');
    let mut right = b.split('.');
    loop {
        match (left.next(), right.next()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) => {
                let order = match (x.parse::<u64>(), y.parse::<u64>()) {
                    (Ok(x), Ok(y)) => x.cmp(&y),
                    _ => x.cmp(y),
                };
                if order != Ordering::Equal {
                    return order;
                }
            }
        }
    }
}

/// A directory named `A` or `A X.Y.Z` that holds `package.mo`.
fn package_dir_if_present(loader: &dyn Loader, dir: &Path) -> Option<TopLevelPackage> {
    let (name, version) = split_versioned_name(dir.file_name()?.to_str()?)?;
    loader
        .is_file(&dir.join("package.mo"))
        .then(|| TopLevelPackage {
            name,
            version,
            path: dir.to_owned(),
            storage: Storage::Directory,
        })
}

/// A file named `A.mo` or `A X.Y.Z.mo`.
fn package_file_if_named(file: &Path) -> Option<TopLevelPackage> {
    let stem = file.file_name()?.to_str()?.strip_suffix(".mo")?;
    let (name, version) = split_versioned_name(stem)?;
    Some(TopLevelPackage {
        name,
        version,
        path: file.to_owned(),
        storage: Storage::File,
    })
}

/// `"Modelica 4.1.0"` → (`Modelica`, `Some("4.1.0")`); `"Modelica"` →
/// (`Modelica`, `None`). The name must be a plain Modelica identifier.
fn split_versioned_name(entry: &str) -> Option<(String, Option<String>)> {
    let (name, version) = match entry.split_once(' ') {
        Some((name, version)) if !version.trim().is_empty() => {
            (name, Some(version.trim().to_owned()))
        }
        Some(_) => return None,
        None => (entry, None),
    };
    is_ident(name).then(|| (name.to_owned(), version))
}

/// A Modelica IDENT without quotes (MLS 2.3.1): a letter or `_`, then
/// letters, digits or `_`.
pub fn is_ident(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Lists every file of `package` in load order, reading only directory
/// listings and `package.order` files (which are registered in `db`, so
/// diagnostics can point into them). MLS 13.4.1: `package.mo` comes first,
/// then the sub-entities named by `package.order`, in its order, then the
/// sub-entities it does not name, sorted by name.
pub fn list_library_files(
    loader: &dyn Loader,
    db: &mut SourceDb,
    package: &TopLevelPackage,
) -> LibraryListing {
    let mut listing = LibraryListing::default();
    let place = package.place();
    match package.storage {
        Storage::File => listing.files.push(LibraryFile {
            path: package.path.clone(),
            place,
        }),
        Storage::Directory => walk_package_dir(loader, db, &package.path, place, 0, &mut listing),
    }
    listing
}

/// A sub-entity of a package directory (MLS 13.4.1).
struct SubEntity {
    name: String,
    path: PathBuf,
    storage: Storage,
}

fn walk_package_dir(
    loader: &dyn Loader,
    db: &mut SourceDb,
    dir: &Path,
    place: LibraryPlace,
    depth: usize,
    listing: &mut LibraryListing,
) {
    let package_file = dir.join("package.mo");
    listing.files.push(LibraryFile {
        path: package_file.clone(),
        place: place.clone(),
    });
    if depth >= MAX_PACKAGE_DEPTH {
        listing.errors.push(LoadError::new(
            dir,
            format!("package directories nest deeper than {MAX_PACKAGE_DEPTH} levels"),
        ));
        return;
    }
    let entries = match loader.list_dir(dir) {
        Ok(entries) => entries,
        Err(error) => {
            listing.errors.push(LoadError::io(dir, &error));
            return;
        }
    };
    let mut pending: Vec<SubEntity> = entries
        .into_iter()
        .filter_map(|entry| {
            let path = dir.join(&entry.name);
            match entry.kind {
                EntryKind::Dir if is_ident(&entry.name) => loader
                    .is_file(&path.join("package.mo"))
                    .then_some(SubEntity {
                        name: entry.name,
                        path,
                        storage: Storage::Directory,
                    }),
                EntryKind::File => {
                    let name = entry.name.strip_suffix(".mo")?;
                    (name != "package" && is_ident(name)).then(|| SubEntity {
                        name: name.to_owned(),
                        path,
                        storage: Storage::File,
                    })
                }
                EntryKind::Dir => None,
            }
        })
        .collect();
    // By name; a directory before a file of the same name (MLS 13.4.1
    // forbids having both, and `try_locate_class` prefers the directory).
    pending.sort_by(|a, b| {
        a.name
            .cmp(&b.name)
            .then_with(|| (a.storage == Storage::File).cmp(&(b.storage == Storage::File)))
    });

    let mut ordered = Vec::new();
    let order_path = dir.join("package.order");
    if loader.is_file(&order_path) {
        match loader.read(&order_path) {
            Ok(bytes) => {
                let order_file = db.set_file_bytes(&order_path, &bytes);
                let text = db.text(order_file).clone();
                let mut not_on_disk = Vec::new();
                for (name, range) in package_order_names(&text) {
                    let before = ordered.len();
                    let mut i = 0;
                    while i < pending.len() {
                        if pending[i].name == name {
                            ordered.push(pending.remove(i));
                        } else {
                            i += 1;
                        }
                    }
                    let listed_twice = listing_has_name(&ordered[..before], name);
                    if ordered.len() == before && !listed_twice {
                        not_on_disk.push(OrderEntry {
                            name: name.to_owned(),
                            span: Span::new(order_file, range),
                        });
                    }
                }
                listing.orders.push(PackageOrder {
                    order_file,
                    package_file,
                    not_on_disk,
                });
            }
            Err(error) => listing.errors.push(LoadError::io(&order_path, &error)),
        }
    }
    ordered.append(&mut pending);

    for entity in ordered {
        let child = place.child(&entity.name);
        match entity.storage {
            Storage::File => listing.files.push(LibraryFile {
                path: entity.path,
                place: child,
            }),
            Storage::Directory => {
                walk_package_dir(loader, db, &entity.path, child, depth + 1, listing);
            }
        }
    }
}

fn listing_has_name(entities: &[SubEntity], name: &str) -> bool {
    entities.iter().any(|entity| entity.name == name)
}

/// The names in a `package.order` text with their byte ranges: one per
/// non-blank line, surrounding whitespace trimmed. `extends A.B` lines (MLS
/// 13.4.1 allows them for extends-clauses in `package.mo`) are skipped.
fn package_order_names(text: &str) -> Vec<(&str, Range<usize>)> {
    let mut names = Vec::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let start = offset;
        offset += line.len();
        let trimmed = line.trim_start();
        let lead = line.len() - trimmed.len();
        let name = trimmed.trim_end();
        if name.is_empty() || name.starts_with("extends ") {
            continue;
        }
        let begin = start + lead;
        names.push((name, begin..begin + name.len()));
    }
    names
}

/// `WL001` for each `package.order` entry that is neither on disk nor
/// declared in `package.mo`. `declared` answers whether `package.mo`
/// declares a name (a class or a constant, MLS 13.4.1).
pub fn missing_order_entries(
    order: &PackageOrder,
    declared: impl Fn(&str) -> bool,
) -> Vec<Diagnostic> {
    order
        .not_on_disk
        .iter()
        .filter(|entry| !declared(&entry.name))
        .map(|entry| {
            Diagnostic::warning(
                codes::WL001,
                format!("package.order names `{}`, which does not exist", entry.name),
                entry.span,
            )
            .with_hint(format!(
                "no `{0}.mo`, no `{0}/package.mo` and no declaration in `package.mo`; \
                 remove the line or add the class (MLS 13.4.1)",
                entry.name
            ))
        })
        .collect()
}

/// `EL002` when a file's `within` clause disagrees with its place in the
/// library (MLS 13.4.3). `within` is the clause's name as lowered (`None` for
/// no clause, `""` for `within;`), `clause` its span, and `insert_at` where a
/// missing clause belongs (an empty span before the first class).
pub fn within_diagnostic(
    place: &LibraryPlace,
    within: Option<&str>,
    clause: Option<Span>,
    insert_at: Span,
) -> Option<Diagnostic> {
    let found = within.filter(|name| !name.is_empty());
    let expected = place.expected_within();
    let at = clause.unwrap_or(insert_at);
    let diagnostic = match (expected, found) {
        (Some(expected), Some(found)) if expected == found => return None,
        (None, None) => return None,
        (Some(expected), None) => Diagnostic::error(
            codes::EL002,
            format!("missing `within {expected};` for a class stored in `{expected}`"),
            at,
        )
        .with_hint(format!(
            "a file that stores `{}` starts with `within {expected};` (MLS 13.4.3)",
            place.class_name()
        )),
        (None, Some(found)) => Diagnostic::error(
            codes::EL002,
            format!("`within {found};` on a top-level class"),
            at,
        )
        .with_hint(format!(
            "`{}` is a top-level package here; write `within;` or remove the clause (MLS 13.4.3)",
            place.class_name()
        )),
        (Some(expected), Some(found)) => Diagnostic::error(
            codes::EL002,
            format!("`within {found};` but the file is stored in `{expected}`"),
            at,
        )
        .with_hint(format!(
            "write `within {expected};`, or move the file to where `{found}` is stored (MLS 13.4.3)"
        )),
    };
    Some(diagnostic)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FsLoader;

    fn fixtures() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../test-fixtures/lib")
    }

    /// Paths relative to the fixture root, with `/` separators.
    fn relative(path: &Path) -> String {
        path.strip_prefix(fixtures())
            .expect("fixture path")
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join("/")
    }

    fn roots() -> LibraryRoots {
        let mut roots = LibraryRoots::new();
        roots.add_dir(&FsLoader, &fixtures()).expect("fixture root");
        roots
    }

    #[test]
    fn discovers_top_level_packages_by_listing_only() {
        let packages = packages_in_root(&FsLoader, &fixtures()).expect("listing");
        let found: Vec<(String, Option<String>, String, Storage)> = packages
            .iter()
            .filter(|p| ["MiniLib", "Solo", "Versioned"].contains(&p.name.as_str()))
            .map(|p| {
                (
                    p.name.clone(),
                    p.version.clone(),
                    relative(&p.path),
                    p.storage,
                )
            })
            .collect();
        assert_eq!(
            found,
            [
                ("MiniLib".into(), None, "MiniLib".into(), Storage::Directory),
                ("Solo".into(), None, "Solo.mo".into(), Storage::File),
                (
                    "Versioned".into(),
                    Some("1.2.0".into()),
                    "Versioned 1.2.0".into(),
                    Storage::Directory
                ),
            ]
        );
        // `NotAPackage/` has no package.mo and `notes.txt` is not Modelica.
        assert!(
            !packages
                .iter()
                .any(|p| p.name == "NotAPackage" || p.name == "notes")
        );
    }

    #[test]
    fn walks_a_library_in_package_order() {
        let package = roots()
            .try_find_top_level(&FsLoader, "MiniLib")
            .expect("MiniLib");
        let mut db = SourceDb::new();
        let listing = list_library_files(&FsLoader, &mut db, &package);
        let files: Vec<(String, &str)> = listing
            .files
            .iter()
            .map(|f| (relative(&f.path), f.place.class_name()))
            .collect();
        assert_eq!(
            files,
            [
                ("MiniLib/package.mo".into(), "MiniLib"),
                ("MiniLib/Sub/package.mo".into(), "MiniLib.Sub"),
                ("MiniLib/Sub/B.mo".into(), "MiniLib.Sub.B"),
                ("MiniLib/Sub/A.mo".into(), "MiniLib.Sub.A"),
                ("MiniLib/Single.mo".into(), "MiniLib.Single"),
                // Not in package.order: after the listed entries, by name.
                ("MiniLib/Extra.mo".into(), "MiniLib.Extra"),
            ]
        );
        assert!(listing.errors.is_empty(), "{:?}", listing.errors);

        let order = &listing.orders[0];
        assert_eq!(relative(&order.package_file), "MiniLib/package.mo");
        let names: Vec<&str> = order.not_on_disk.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["Constants", "Missing"]);
        let text = db.text(order.order_file);
        assert_eq!(&text[order.not_on_disk[1].span.range()], "Missing");
        // `Sub/package.order` names only what is on disk.
        assert!(listing.orders[1].not_on_disk.is_empty());

        // `Constants` is declared in package.mo; `Missing` is nowhere.
        let warnings = missing_order_entries(order, |name| name == "Constants");
        assert_eq!(warnings.len(), 1);
        assert_eq!(warnings[0].code, codes::WL001);
        assert_eq!(warnings[0].span, Some(order.not_on_disk[1].span));
    }

    #[test]
    fn walks_versioned_and_single_file_packages() {
        let roots = roots();
        let mut db = SourceDb::new();
        let versioned = roots
            .try_find_top_level(&FsLoader, "Versioned")
            .expect("Versioned");
        let listing = list_library_files(&FsLoader, &mut db, &versioned);
        let files: Vec<(String, &str)> = listing
            .files
            .iter()
            .map(|f| (relative(&f.path), f.place.class_name()))
            .collect();
        assert_eq!(
            files,
            [
                ("Versioned 1.2.0/package.mo".into(), "Versioned"),
                ("Versioned 1.2.0/Util.mo".into(), "Versioned.Util"),
            ]
        );
        assert!(listing.orders.is_empty());

        let solo = roots.try_find_top_level(&FsLoader, "Solo").expect("Solo");
        let listing = list_library_files(&FsLoader, &mut db, &solo);
        assert_eq!(listing.files.len(), 1);
        assert_eq!(relative(&listing.files[0].path), "Solo.mo");
        assert_eq!(db.len(), 0, "walking reads no .mo file");
    }

    #[test]
    fn locates_classes_by_qualified_name() {
        let roots = roots();
        let locate = |name: &str| {
            let source = roots.try_locate_class(&FsLoader, name)?;
            let files: Vec<String> = source.files().map(|f| relative(&f.path)).collect();
            Some((
                files,
                source.file.place.class_name().to_owned(),
                source.nested,
            ))
        };
        assert_eq!(
            locate("MiniLib.Sub.A"),
            Some((
                vec![
                    "MiniLib/package.mo".into(),
                    "MiniLib/Sub/package.mo".into(),
                    "MiniLib/Sub/A.mo".into()
                ],
                "MiniLib.Sub.A".into(),
                vec![]
            ))
        );
        // A package stored as a directory.
        assert_eq!(
            locate("MiniLib.Sub"),
            Some((
                vec!["MiniLib/package.mo".into(), "MiniLib/Sub/package.mo".into()],
                "MiniLib.Sub".into(),
                vec![]
            ))
        );
        // Nested inside a single file.
        assert_eq!(
            locate("MiniLib.Single.Inner"),
            Some((
                vec!["MiniLib/package.mo".into(), "MiniLib/Single.mo".into()],
                "MiniLib.Single".into(),
                vec!["Inner".into()]
            ))
        );
        // Possibly nested inside package.mo.
        assert_eq!(
            locate("MiniLib.Constants.pi"),
            Some((
                vec!["MiniLib/package.mo".into()],
                "MiniLib".into(),
                vec!["Constants".into(), "pi".into()]
            ))
        );
        assert_eq!(
            locate("Versioned.Util"),
            Some((
                vec![
                    "Versioned 1.2.0/package.mo".into(),
                    "Versioned 1.2.0/Util.mo".into()
                ],
                "Versioned.Util".into(),
                vec![]
            ))
        );
        assert_eq!(
            locate("Solo.Part"),
            Some((vec!["Solo.mo".into()], "Solo".into(), vec!["Part".into()]))
        );
        assert_eq!(locate("Nowhere.A"), None);
        assert_eq!(locate("MiniLib..A"), None);
    }

    #[test]
    fn a_package_directory_can_be_named_directly() {
        let mut roots = LibraryRoots::new();
        roots
            .add_dir(&FsLoader, &fixtures().join("Versioned 1.2.0"))
            .expect("package dir");
        let packages = roots.top_level_packages(&FsLoader);
        assert_eq!(packages.len(), 1);
        assert_eq!(packages[0].name, "Versioned");
        assert_eq!(packages[0].version.as_deref(), Some("1.2.0"));
        assert!(
            roots
                .add_dir(&FsLoader, &fixtures().join("absent"))
                .is_err()
        );
    }

    #[test]
    fn modelicapath_roots_come_after_explicit_ones_and_first_root_wins() {
        let mut roots = LibraryRoots::new();
        roots
            .add_dir(&FsLoader, &fixtures().join("MiniLib"))
            .expect("package dir");
        let path = std::env::join_paths([fixtures(), PathBuf::from("/nonexistent")]).expect("path");
        roots.add_modelicapath(&path);
        assert_eq!(roots.dirs().count(), 3);
        let mini = roots
            .try_find_top_level(&FsLoader, "MiniLib")
            .expect("MiniLib");
        assert_eq!(relative(&mini.path), "MiniLib");
        assert!(roots.try_find_top_level(&FsLoader, "Solo").is_some());
        let names: Vec<String> = roots
            .top_level_packages(&FsLoader)
            .into_iter()
            .map(|p| p.name)
            .collect();
        assert_eq!(names.iter().filter(|n| *n == "MiniLib").count(), 1);
    }

    #[test]
    fn versions_compare_numerically() {
        assert_eq!(compare_versions("4.10.0", "4.9.1"), Ordering::Greater);
        assert_eq!(compare_versions("3.2", "3.2.3"), Ordering::Less);
        assert_eq!(compare_versions("1.0.0", "1.0.0"), Ordering::Equal);
        assert_eq!(
            split_versioned_name("Modelica 4.1.0"),
            Some(("Modelica".into(), Some("4.1.0".into())))
        );
        assert_eq!(
            split_versioned_name("Modelica"),
            Some(("Modelica".into(), None))
        );
        assert_eq!(split_versioned_name("1Lib"), None);
        assert_eq!(split_versioned_name("Lib "), None);
    }

    #[test]
    fn package_order_lines() {
        let names = package_order_names("A\r\n  B \n\nextends X.Y\nC");
        assert_eq!(names, [("A", 0..1), ("B", 5..6), ("C", 21..22)]);
    }

    #[test]
    fn within_clause_is_checked_against_the_place() {
        let file = FileId(0);
        let clause = Some(Span::new(file, 20..42));
        let insert_at = Span::new(file, 43..43);
        let nested = LibraryPlace::new("MiniLib.Sub.A");
        assert_eq!(
            within_diagnostic(&nested, Some("MiniLib.Sub"), clause, insert_at),
            None
        );
        let wrong =
            within_diagnostic(&nested, Some("MiniLib.Wrong"), clause, insert_at).expect("EL002");
        assert_eq!(wrong.code, codes::EL002);
        assert_eq!(wrong.span, clause);
        assert!(wrong.hints[0].contains("within MiniLib.Sub;"));

        let missing = within_diagnostic(&nested, None, None, insert_at).expect("EL002");
        assert_eq!(missing.span, Some(insert_at));
        let bare = within_diagnostic(&nested, Some(""), clause, insert_at).expect("EL002");
        assert_eq!(bare.span, clause);

        let top = LibraryPlace::new("MiniLib");
        assert_eq!(within_diagnostic(&top, Some(""), clause, insert_at), None);
        assert_eq!(within_diagnostic(&top, None, None, insert_at), None);
        let extra = within_diagnostic(&top, Some("Foo"), clause, insert_at).expect("EL002");
        assert!(extra.message.contains("top-level"));
    }
}
