//! Embeds `templates/<target>/` (each folder with a `target.toml`) into the
//! crate, so the `causa` binary carries its targets. The crate itself does
//! no IO; this build script only lists files for `include_str!`.
#![allow(
    clippy::disallowed_methods,
    reason = "a build script reads the templates it embeds"
)]

use std::fmt::Write;
use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files(&path, out);
        } else {
            out.push(path);
        }
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let root = manifest.join("../../templates");
    println!("cargo:rerun-if-changed={}", root.display());
    let mut targets: Vec<PathBuf> = std::fs::read_dir(&root)
        .map(|it| {
            it.flatten()
                .map(|e| e.path())
                .filter(|p| p.join("target.toml").is_file())
                .collect()
        })
        .unwrap_or_default();
    targets.sort();
    let mut code = String::from("/// Every file of every target: (path under templates/, text).\n");
    code.push_str("pub static FILES: &[(&str, &str)] = &[\n");
    for t in &targets {
        println!("cargo:rerun-if-changed={}", t.display());
        let mut list = Vec::new();
        files(t, &mut list);
        list.sort();
        for f in list {
            println!("cargo:rerun-if-changed={}", f.display());
            let rel = f.strip_prefix(&root).expect("under templates/");
            let rel = rel.to_string_lossy().replace('\\', "/");
            let abs = f.canonicalize().expect("a file that exists");
            let _ = writeln!(
                code,
                "    ({rel:?}, include_str!({:?})),",
                abs.display().to_string()
            );
        }
    }
    code.push_str("];\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")).join("templates.rs");
    std::fs::write(out, code).expect("OUT_DIR is writable");
}
