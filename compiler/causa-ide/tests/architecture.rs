//! The dependency-direction table of STYLE.md, checked against `cargo
//! metadata` so a boundary break fails a test, not a review (after
//! rust-analyzer's `xtask/src/tidy.rs`).
//!
//! ```text
//! causa-base ← causa-syntax ← causa-lower
//! causa-base ← causa-ir ← causa-lower, causa-flatten, causa-dae, causa-solve, causa-codegen, causa-sim
//! causa-extfun ← causa-dae, causa-sim, causa-codegen (the MSL's external functions, natively;
//!                codegen builds the table objects it embeds with them)
//! causa-ide  → every compiler crate      server → causa-ide      causa-cli → causa-ide, server
//! ```
//!
//! Every crate may use `causa-base`, the foundation types. A new workspace
//! crate must be added to [`ALLOWED`] (and to STYLE.md) before it builds
//! green: adding a crate is a design change.
#![allow(
    clippy::disallowed_methods,
    reason = "this test reads the repository's own sources"
)]

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// Workspace crates each workspace crate may depend on (any dependency
/// kind), besides `causa-base`.
const ALLOWED: &[(&str, &[&str])] = &[
    ("causa-base", &[]),
    ("tree-sitter-modelica", &[]),
    ("causa-syntax", &["tree-sitter-modelica"]),
    ("causa-ir", &[]),
    ("causa-lower", &["causa-syntax", "causa-ir"]),
    ("causa-flatten", &["causa-ir"]),
    ("causa-extfun", &[]),
    ("causa-dae", &["causa-ir", "causa-extfun"]),
    ("causa-solve", &["causa-ir"]),
    ("causa-codegen", &["causa-ir", "causa-extfun"]),
    ("causa-sim", &["causa-ir", "causa-extfun"]),
    (
        "causa-ide",
        &[
            "causa-syntax",
            // The editor queries (highlights, folds) for semantic tokens
            // and folding ranges.
            "tree-sitter-modelica",
            "causa-ir",
            "causa-lower",
            "causa-flatten",
            "causa-dae",
            "causa-solve",
            "causa-codegen",
            "causa-sim",
            // Table files for external table objects (a `Files` reader).
            "causa-extfun",
        ],
    ),
    ("causa-server", &["causa-ide", "causa-syntax"]),
    ("causa-cli", &["causa-ide", "causa-server"]),
];

/// One home per heavy dependency (STYLE.md): external crate → the only
/// workspace crate that may name it.
const HEAVY: &[(&str, &str)] = &[
    ("cranelift-jit", "causa-sim"),
    ("diffsol", "causa-sim"),
    ("minijinja", "causa-codegen"),
    ("tower-lsp", "causa-server"),
    ("tower-lsp-server", "causa-server"),
    ("tokio", "causa-server"),
    ("ropey", "causa-server"),
    // SVG plots of `causa simulate --html` (compiler/causa-cli/src/html_report.rs).
    ("plotters", "causa-cli"),
];

fn metadata() -> Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../Cargo.toml");
    let output = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .arg("--manifest-path")
        .arg(&manifest)
        .output()
        .expect("cargo metadata runs");
    assert!(
        output.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("cargo metadata prints JSON")
}

/// Workspace crate → the names of all its dependencies.
fn dependencies(metadata: &Value) -> BTreeMap<String, BTreeSet<String>> {
    let packages = metadata["packages"].as_array().expect("packages");
    packages
        .iter()
        .map(|package| {
            let name = package["name"].as_str().expect("name").to_owned();
            let deps = package["dependencies"]
                .as_array()
                .expect("dependencies")
                .iter()
                .map(|dep| dep["name"].as_str().expect("dependency name").to_owned())
                .collect();
            (name, deps)
        })
        .collect()
}

#[test]
fn workspace_crates_depend_only_in_the_documented_direction() {
    let deps = dependencies(&metadata());
    let allowed: BTreeMap<&str, &[&str]> = ALLOWED.iter().copied().collect();
    let mut problems = Vec::new();
    for (krate, krate_deps) in &deps {
        let Some(may_use) = allowed.get(krate.as_str()) else {
            problems.push(format!(
                "`{krate}` is not in the dependency table: add it to STYLE.md and to ALLOWED in {}",
                file!()
            ));
            continue;
        };
        for dep in krate_deps {
            let is_workspace_crate = deps.contains_key(dep) || allowed.contains_key(dep.as_str());
            if is_workspace_crate && dep != "causa-base" && !may_use.contains(&dep.as_str()) {
                problems.push(format!("`{krate}` must not depend on `{dep}`"));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    // The table must describe crates that exist, not only future ones.
    for krate in [
        "causa-base",
        "causa-syntax",
        "causa-ir",
        "causa-lower",
        "causa-ide",
        "causa-cli",
    ] {
        assert!(
            deps.contains_key(krate),
            "`{krate}` is missing from the workspace"
        );
    }
}

#[test]
fn heavy_dependencies_have_one_home() {
    let deps = dependencies(&metadata());
    let mut problems = Vec::new();
    for (krate, krate_deps) in &deps {
        for &(heavy, home) in HEAVY {
            if krate_deps.contains(heavy) && krate != home {
                problems.push(format!(
                    "`{krate}` depends on `{heavy}`, whose home is `{home}`"
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn nothing_below_the_ide_layer_reads_the_file_system() {
    // clippy.toml lists std::fs under disallowed-methods; this test keeps the
    // exemptions to the crates allowed to do IO.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut problems = Vec::new();
    for krate in [
        "causa-base",
        "causa-syntax",
        "causa-ir",
        "causa-lower",
        "causa-codegen",
    ] {
        let src = root.join("compiler").join(krate).join("src");
        for file in rust_files(&src) {
            let text = std::fs::read_to_string(&file).expect("readable source");
            if text.contains("clippy::disallowed_methods") {
                problems.push(format!("{} allows disallowed_methods", file.display()));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

fn rust_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return files;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files.extend(rust_files(&path));
        } else if path.extension().is_some_and(|ext| ext == "rs") {
            files.push(path);
        }
    }
    files
}
