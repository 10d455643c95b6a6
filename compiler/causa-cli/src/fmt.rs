//! `causa fmt [--check] FILE...`
//!
//! Formats Modelica files in place with the formatter of `causa-syntax`
//! (through `causa-ide`). With `--check` nothing is written: the files that
//! would change are listed on stdout, one path per line, and the exit status
//! is 1 when there is any.
//!
//! A file with syntax errors, or that is not UTF-8, is never rewritten: its
//! diagnostics are printed and the exit status is 1. Unreadable files (and
//! files that cannot be written) exit with 2.

use crate::render::{Format, Printer};
use crate::{Exit, usage_error};
use causa_base::codes;
use causa_ide::format::FormatError;
use causa_ide::{AnalysisHost, FsLoader, LibraryRoots};
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Args)]
pub struct FmtArgs {
    /// Modelica files to format.
    #[arg(value_name = "FILE", required = true)]
    files: Vec<PathBuf>,

    /// Write nothing; list the files that would change and exit with 1 if
    /// there are any.
    #[arg(long)]
    check: bool,
}

pub fn run(args: FmtArgs) -> Exit {
    let mut host = AnalysisHost::new(Arc::new(FsLoader), LibraryRoots::new());
    let mut io_error = false;
    let mut refused = 0usize;
    let mut changed = Vec::new();
    for path in &args.files {
        let file = match host.load_file(path) {
            Ok(file) => file,
            Err(error) => {
                Printer::new(host.db(), Format::Human).print_load_error(&error);
                io_error = true;
                continue;
            }
        };
        let source = host.db().file(file);
        if let Some(diagnostic) = source.encoding_diagnostic() {
            // The text is a lossy decoding: writing it back would lose bytes.
            debug_assert_eq!(diagnostic.code, codes::EP005);
            Printer::new(host.db(), Format::Human).print(diagnostic);
            refused += 1;
            continue;
        }
        let text = Arc::clone(source.text());
        match causa_ide::format(&text) {
            Ok(formatted) if formatted == *text => {}
            Ok(formatted) => {
                if !args.check
                    && let Err(error) = write(path, &formatted)
                {
                    usage_error(format_args!("cannot write `{}`: {error}", path.display()));
                    io_error = true;
                    continue;
                }
                changed.push(path);
            }
            Err(FormatError::SyntaxError { .. }) => {
                let printer = Printer::new(host.db(), Format::Human);
                for diagnostic in host.analysis().diagnostics(file) {
                    if diagnostic.is_error() {
                        printer.print(&diagnostic);
                    }
                }
                eprintln!(
                    "error: `{}` has syntax errors; not formatted",
                    path.display()
                );
                refused += 1;
            }
            Err(error) => {
                eprintln!("error: `{}`: {error}", path.display());
                refused += 1;
            }
        }
    }
    if args.check {
        list(&changed);
    }
    let verb = if args.check {
        "would reformat"
    } else {
        "reformatted"
    };
    eprintln!(
        "{verb} {} of {} files{}",
        changed.len(),
        args.files.len(),
        if refused > 0 {
            format!(", {refused} not formatted")
        } else {
            String::new()
        }
    );
    if io_error {
        Exit::Usage
    } else if refused > 0 || (args.check && !changed.is_empty()) {
        Exit::ModelErrors
    } else {
        Exit::Ok
    }
}

#[allow(
    clippy::print_stdout,
    reason = "the files that would change are `fmt --check`'s output, for scripts"
)]
fn list(paths: &[&PathBuf]) {
    for path in paths {
        println!("{}", path.display());
    }
}

#[allow(
    clippy::disallowed_methods,
    reason = "the CLI writes formatted files in place; reading goes through the loader"
)]
fn write(path: &std::path::Path, text: &str) -> std::io::Result<()> {
    std::fs::write(path, text)
}
