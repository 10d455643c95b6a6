//! The `causa` command line (DESIGN.md, "The command line").
//!
//! Input: command-line arguments and the `MODELICAPATH` environment
//! variable. Output: diagnostics on stderr and an exit code: 0 success
//! (warnings allowed), 1 the model has errors, 2 usage or I/O error.
//!
//! Invariant: this crate only parses arguments, calls `causa-ide` and prints;
//! it holds no compiler logic. Nothing is written to stdout by `check`.

mod check;
mod render;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Causa, a Modelica compiler.
#[derive(Parser)]
#[command(name = "causa", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check Modelica files, a model or whole libraries for errors.
    #[command(
        after_help = "Exit status: 0 no errors (warnings allowed), 1 errors found, 2 usage or I/O error.\nLibrary roots: the --lib directories, then MODELICAPATH (separated by ':')."
    )]
    Check(check::CheckArgs),
}

/// The exit codes of every `causa` command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    Ok = 0,
    ModelErrors = 1,
    Usage = 2,
}

impl From<Exit> for ExitCode {
    fn from(exit: Exit) -> ExitCode {
        ExitCode::from(exit as u8)
    }
}

/// Prints a usage or I/O problem (not a diagnostic about a model).
pub fn usage_error(message: impl std::fmt::Display) -> Exit {
    eprintln!("error: {message}");
    Exit::Usage
}

fn main() -> ExitCode {
    // clap exits with 2 on bad arguments and 0 for --help / --version.
    let cli = Cli::parse();
    match cli.command {
        Command::Check(args) => check::run(args).into(),
    }
}
