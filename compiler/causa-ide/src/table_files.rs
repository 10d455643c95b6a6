//! The table files that external table objects read
//! (`CombiTimeTable(tableOnFile = true, fileName = …)`), through the
//! session's loader. A relative name is relative to the directory of the
//! file that holds the model; a file may only be read inside that
//! directory or a library root (DESIGN.md, Trust: no reads outside the
//! workspace and the library roots).

use crate::loader::Loader;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

pub struct LoaderFiles {
    loader: Arc<dyn Loader>,
    /// The model file's directory.
    base: Option<PathBuf>,
    /// Directories reads may reach: `base` and the library roots.
    allowed: Vec<PathBuf>,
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
        }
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
        if name.contains("://") {
            return Err(format!(
                "the table file `{name}`: URIs are not resolved yet (give a path relative to the model's file)"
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
                "the table file `{}` is outside the model's directory and the library roots",
                path.display()
            ));
        }
        let bytes = self
            .loader
            .read(&path)
            .map_err(|e| format!("the table file `{}` cannot be read: {e}", path.display()))?;
        Ok(String::from_utf8_lossy(&bytes).into_owned())
    }
}
