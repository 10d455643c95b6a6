//! Building an `.fmu` from the files an FMI target rendered
//! (`templates/fmi2`, `templates/fmi3`): the C source is compiled with the
//! system C compiler into `binaries/<platform>/<model>.so`, and everything
//! is zipped (in memory, stored) into one archive.
//!
//! This is IO (a scratch folder, a compiler process), which is why it lives
//! here and not in `causa-codegen`, which returns files as data.
//!
//! Invariant: the scratch folder is removed on every path; nothing else on
//! disk is touched. The compiler is `$CC`, else `cc`.
#![allow(
    clippy::disallowed_methods,
    reason = "building an FMU writes the sources for the C compiler and reads the shared library it makes"
)]

use causa_codegen::OutputFile;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A built archive: its file name and bytes, and what the compiler said.
#[derive(Clone, Debug)]
pub struct Package {
    pub name: String,
    pub bytes: Vec<u8>,
    pub compiler_output: String,
}

/// How to build: from the target's `[options]` (`platform`, `source`).
#[derive(Clone, Debug)]
pub struct FmuOptions {
    /// `binaries/<platform>/` (`x86_64-linux` for FMI 3, `linux64` for 2).
    pub platform: String,
    /// The C file among the outputs (`sources/<model>.c`).
    pub source: String,
    /// The model identifier: the shared library's and the archive's stem.
    pub model_identifier: String,
}

struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch_dir() -> Result<Scratch, String> {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or_default();
    let dir = std::env::temp_dir().join(format!("causa-fmu-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    Ok(Scratch(dir))
}

fn write_file(root: &Path, name: &str, bytes: &[u8]) -> Result<(), String> {
    let path = root.join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    }
    std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// Compiles `options.source` of `files` into a shared library and zips the
/// files with it as `<model identifier>.fmu`. `Err` says what failed (no C
/// compiler, a compile error with its output, an archive error).
pub fn build(files: &[OutputFile], options: &FmuOptions) -> Result<Package, String> {
    let scratch = scratch_dir()?;
    for f in files {
        write_file(&scratch.0, &f.name, f.text.as_bytes())?;
    }
    let binary = format!(
        "binaries/{}/{}.so",
        options.platform, options.model_identifier
    );
    let out = scratch.0.join(&binary);
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    }
    let source = scratch.0.join(&options.source);
    let include = source.parent().unwrap_or(&scratch.0).to_path_buf();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_owned());
    let output = Command::new(&cc)
        .args([
            "-std=c99",
            "-O2",
            "-fPIC",
            "-shared",
            "-Wall",
            "-fvisibility=default",
        ])
        .arg("-I")
        .arg(&include)
        .arg("-o")
        .arg(&out)
        .arg(&source)
        .arg("-lm")
        .output()
        .map_err(|e| format!("cannot run the C compiler `{cc}`: {e}"))?;
    let compiler_output = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    if !output.status.success() {
        return Err(format!(
            "`{cc}` failed to compile {}:\n{compiler_output}",
            options.source
        ));
    }
    let library = std::fs::read(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let bytes = zip_files(files, &binary, &library).map_err(|e| format!("zip: {e}"))?;
    Ok(Package {
        name: format!("{}.fmu", options.model_identifier),
        bytes,
        compiler_output,
    })
}

/// The archive: `modelDescription.xml` first, then the other files, then
/// the shared library.
fn zip_files(
    files: &[OutputFile],
    binary: &str,
    library: &[u8],
) -> zip::result::ZipResult<Vec<u8>> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let stored = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .unix_permissions(0o644);
    let mut ordered: Vec<&OutputFile> = files.iter().collect();
    ordered.sort_by_key(|f| f.name != "modelDescription.xml");
    for f in ordered {
        zip.start_file(f.name.as_str(), stored)?;
        zip.write_all(f.text.as_bytes())?;
    }
    zip.start_file(binary, stored.unix_permissions(0o755))?;
    zip.write_all(library)?;
    Ok(zip.finish()?.into_inner())
}
