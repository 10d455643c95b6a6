//! The table files that external table objects read
//! (`CombiTimeTable(tableOnFile = true, fileName = …)`), through the
//! session's loader. A relative name is relative to the directory of the
//! file that holds the model; a file may only be read inside that
//! directory or a library root (DESIGN.md, Trust: no reads outside the
//! workspace and the library roots). The same files serve `ModelicaIO`'s
//! MAT-file readers and resolve `modelica://` URIs (`loadResource`); a
//! run given a write directory (a trusted run) writes `ModelicaIO`'s
//! files there.

use crate::library::{LibraryRoots, Storage};
use crate::loader::Loader;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

pub struct LoaderFiles {
    loader: Arc<dyn Loader>,
    /// The model file's directory.
    base: Option<PathBuf>,
    /// Directories reads may reach: `base` and the library roots.
    allowed: Vec<PathBuf>,
    /// The roots `modelica://` URIs are resolved in.
    uris: Option<LibraryRoots>,
    /// Where files may be written (relative names are relative to it);
    /// `None`: nowhere.
    write_dir: Option<PathBuf>,
}

/// The file a `modelica://Class.Name/path` URI names (MLS 13.5): `path`
/// relative to the directory that stores `Class.Name` (a nested class
/// without a directory of its own: its package's directory). A name
/// without a scheme (or `file://`) is a file name as it is.
pub fn resolve_uri(roots: &LibraryRoots, loader: &dyn Loader, uri: &str) -> Option<PathBuf> {
    if let Some(rest) = uri.strip_prefix("file://") {
        return Some(PathBuf::from(rest));
    }
    let Some(rest) = uri
        .strip_prefix("modelica://")
        .or_else(|| uri.strip_prefix("Modelica://"))
    else {
        return (!uri.contains("://")).then(|| PathBuf::from(uri));
    };
    let (class, path) = rest.split_once('/').unwrap_or((rest, ""));
    let mut parts = class.split('.');
    let top = roots.try_find_top_level(loader, parts.next()?)?;
    let mut dir = match top.storage {
        Storage::Directory => top.path.clone(),
        Storage::File => top.path.parent()?.to_path_buf(),
    };
    if top.storage == Storage::Directory {
        for p in parts {
            let sub = dir.join(p);
            if !loader.is_dir(&sub) {
                break;
            }
            dir = sub;
        }
    }
    Some(normalize(&dir.join(path)))
}

/// `a/./b/../c` → `a/c`, without touching the file system.
fn normalize(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                let last_is_name =
                    matches!(out.components().next_back(), Some(Component::Normal(_)));
                if last_is_name {
                    out.pop();
                } else if !out.has_root() {
                    out.push("..");
                }
            }
            other => out.push(other),
        }
    }
    out
}

impl LoaderFiles {
    pub fn new(
        loader: Arc<dyn Loader>,
        model_file: Option<&Path>,
        roots: Vec<PathBuf>,
    ) -> LoaderFiles {
        let base = model_file
            .and_then(Path::parent)
            .map(|d| {
                if d.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    d
                }
            })
            .map(normalize_keep_dot);
        let mut allowed: Vec<PathBuf> = roots.iter().map(|r| normalize(r)).collect();
        if let Some(b) = &base {
            allowed.push(b.clone());
        }
        LoaderFiles {
            loader,
            base,
            allowed,
            uris: None,
            write_dir: None,
        }
    }

    /// The files a session's compilation and runs may read: inside the
    /// library roots and the model file's directory (when given), with
    /// `modelica://` URIs resolved in the roots.
    pub fn for_session(host: &crate::AnalysisHost, model_file: Option<&Path>) -> LoaderFiles {
        LoaderFiles::new(
            host.shared_loader(),
            model_file,
            host.roots().dirs().map(Path::to_path_buf).collect(),
        )
        .with_uris(host.roots().clone())
    }

    /// Lets `ModelicaIO_writeRealMatrix` write files, relative names in
    /// `dir` (a trusted run only).
    pub fn writing_to(mut self, dir: &Path) -> LoaderFiles {
        self.write_dir = Some(dir.to_path_buf());
        self
    }

    fn write_path(&self, name: &str) -> Result<PathBuf, String> {
        let dir = self.write_dir.as_ref().ok_or_else(|| {
            format!(
                "the file `{name}` cannot be written here (files are written only in a trusted simulation run)"
            )
        })?;
        Ok(normalize(&dir.join(name)))
    }

    /// Resolves `modelica://` URIs in `roots` (`loadResource`).
    pub fn with_uris(mut self, roots: LibraryRoots) -> LoaderFiles {
        self.uris = Some(roots);
        self
    }

    fn read(&self, name: &str) -> Result<Vec<u8>, String> {
        if name.contains("://") {
            return Err(format!(
                "the file `{name}`: URIs are not resolved here (use `loadResource` or a path relative to the model's file)"
            ));
        }
        let p = Path::new(name);
        let path = if p.is_absolute() {
            normalize(p)
        } else {
            match &self.base {
                Some(b) if b != Path::new(".") => normalize(&b.join(p)),
                _ => normalize(p),
            }
        };
        let inside = |dir: &PathBuf| {
            dir == Path::new(".") && path.is_relative() && !path.starts_with("..")
                || path.starts_with(dir)
        };
        if !self.allowed.iter().any(inside) {
            return Err(format!(
                "the file `{}` is outside the model's directory and the library roots",
                path.display()
            ));
        }
        self.loader
            .read(&path)
            .map_err(|e| format!("the file `{}` cannot be read: {e}", path.display()))
    }
}

fn normalize_keep_dot(p: &Path) -> PathBuf {
    let n = normalize(p);
    if n.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        n
    }
}

impl causa_extfun::Files for LoaderFiles {
    fn read_text(&self, name: &str) -> Result<String, String> {
        self.read(name)
            .map(|bytes| String::from_utf8_lossy(&bytes).into_owned())
    }

    fn read_bytes(&self, name: &str) -> Result<Vec<u8>, String> {
        self.read(name)
    }

    fn resolve_uri(&self, uri: &str) -> Result<String, String> {
        let roots = self
            .uris
            .as_ref()
            .ok_or_else(|| format!("the URI `{uri}` cannot be resolved here"))?;
        let path = resolve_uri(roots, &*self.loader, uri)
            .ok_or_else(|| format!("the URI `{uri}` names no library on the library path"))?;
        Ok(path.to_string_lossy().into_owned())
    }

    fn file_type(&self, name: &str) -> Result<i64, String> {
        let path = self.write_path(name)?;
        Ok(match std::fs::symlink_metadata(&path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => 1,
            Err(e) => return Err(format!("the file `{}`: {e}", path.display())),
            Ok(m) if m.is_file() => 2,
            Ok(m) if m.is_dir() => 3,
            Ok(_) => 4,
        })
    }

    fn remove_file(&self, name: &str) -> Result<(), String> {
        let path = self.write_path(name)?;
        std::fs::remove_file(&path)
            .map_err(|e| format!("the file `{}` cannot be removed: {e}", path.display()))
    }

    #[allow(
        clippy::disallowed_methods,
        reason = "a trusted run's own output files, not model sources"
    )]
    fn read_written(&self, name: &str) -> Option<Vec<u8>> {
        std::fs::read(self.write_path(name).ok()?).ok()
    }

    #[allow(
        clippy::disallowed_methods,
        reason = "a trusted run's own output files, not model sources"
    )]
    fn write_bytes(&self, name: &str, bytes: &[u8]) -> Result<(), String> {
        let path = self.write_path(name)?;
        std::fs::write(&path, bytes)
            .map_err(|e| format!("the file `{}` cannot be written: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fs_loader::FsLoader;
    use causa_extfun::Files;

    #[test]
    #[allow(
        clippy::disallowed_methods,
        reason = "the test lays out a library on disk"
    )]
    fn modelica_uris_resolve_in_the_class_directory() {
        let root = std::env::temp_dir().join(format!("causa-uri-{}", std::process::id()));
        let lib = root.join("Lib");
        std::fs::create_dir_all(lib.join("Sub/Resources")).expect("dir");
        std::fs::write(lib.join("package.mo"), "package Lib end Lib;").expect("write");
        std::fs::write(
            lib.join("Sub/package.mo"),
            "within Lib; package Sub end Sub;",
        )
        .expect("write");
        let mut roots = LibraryRoots::new();
        roots.add_dir(&FsLoader, &root).expect("root");
        let r = |uri: &str| resolve_uri(&roots, &FsLoader, uri);
        assert_eq!(
            r("modelica://Lib/Resources/a.mat"),
            Some(lib.join("Resources/a.mat"))
        );
        assert_eq!(
            r("modelica://Lib.Sub/Resources/b.txt"),
            Some(lib.join("Sub/Resources/b.txt"))
        );
        // A nested class without a directory: its package's directory.
        assert_eq!(r("modelica://Lib.Sub.C/x"), Some(lib.join("Sub/x")));
        assert_eq!(r("modelica://NoSuchLib/x"), None);
        assert_eq!(r("/abs/file.mat"), Some(PathBuf::from("/abs/file.mat")));
        assert_eq!(r("https://example.org/x"), None);
        let files = LoaderFiles::new(Arc::new(FsLoader), None, vec![root.clone()]);
        assert!(files.resolve_uri("modelica://Lib/x").is_err());
        let files = files.with_uris(roots.clone());
        assert_eq!(
            files.resolve_uri("modelica://Lib/x").expect("resolves"),
            lib.join("x").to_string_lossy()
        );
        // Reads stay inside the roots.
        assert!(files.read_bytes("/etc/hostname").is_err());
        std::fs::remove_dir_all(&root).ok();
    }
}
