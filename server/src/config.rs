//! Settings and library roots. Roots come, in this order (the first root
//! holding a name wins, MLS 13.3), from the `causa.libraries` setting, the
//! workspace folders and `MODELICAPATH`. A root that cannot be read is
//! logged and skipped: `initialize` never fails because of a library.

use causa_ide::{LibraryRoots, Loader};
use serde::Deserialize;
use std::ffi::OsString;
use std::path::PathBuf;

/// The `causa` settings section, from `initializationOptions` or
/// `workspace/configuration`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(rename_all = "camelCase", default)]
pub struct Settings {
    /// Library directories (a root of packages, or one package directory).
    pub libraries: Vec<PathBuf>,
    /// Milliseconds without a newer edit before the semantic diagnostics
    /// (the flattener) run; syntax diagnostics do not wait.
    pub diagnostics_delay_ms: Option<u64>,
}

impl Settings {
    /// Reads either `{ "libraries": [...] }` or `{ "causa": { ... } }`;
    /// anything else gives the defaults (and a message for the log).
    pub fn from_json(value: &serde_json::Value) -> Result<Settings, String> {
        let section = value.get("causa").unwrap_or(value);
        if section.is_null() {
            return Ok(Settings::default());
        }
        serde_json::from_value(section.clone())
            .map_err(|e| format!("ignoring invalid causa settings: {e}"))
    }
}

/// Builds the library roots; returns them with one message per root that
/// could not be used.
pub fn library_roots(
    loader: &dyn Loader,
    settings: &Settings,
    workspace_dirs: &[PathBuf],
    modelicapath: Option<OsString>,
) -> (LibraryRoots, Vec<String>) {
    let mut roots = LibraryRoots::new();
    let mut problems = Vec::new();
    for dir in settings.libraries.iter().chain(workspace_dirs) {
        if let Err(error) = roots.add_dir(loader, dir) {
            problems.push(format!("library root {} skipped: {error}", dir.display()));
        }
    }
    if let Some(path) = modelicapath {
        roots.add_modelicapath(&path);
    }
    (roots, problems)
}

#[cfg(test)]
mod tests {
    use super::*;
    use causa_ide::FsLoader;
    use serde_json::json;

    #[test]
    fn settings_come_in_either_shape() {
        let direct = Settings::from_json(&json!({"libraries": ["/a"]})).expect("valid");
        let nested = Settings::from_json(&json!({"causa": {"libraries": ["/a"]}})).expect("valid");
        assert_eq!(direct, nested);
        assert_eq!(direct.libraries, [PathBuf::from("/a")]);
        assert_eq!(Settings::from_json(&json!(null)), Ok(Settings::default()));
        assert!(Settings::from_json(&json!({"libraries": 3})).is_err());
    }

    #[test]
    fn missing_roots_are_skipped_with_a_message() {
        let settings = Settings {
            libraries: vec![PathBuf::from("/definitely/not/here")],
            ..Settings::default()
        };
        let (roots, problems) = library_roots(&FsLoader, &settings, &[], None);
        assert_eq!(roots.dirs().count(), 0);
        assert_eq!(problems.len(), 1, "{problems:?}");
    }
}
