//! The `causa` command line (DESIGN.md, "The command line").
//!
//! Input: command-line arguments and the `MODELICAPATH` environment
//! variable. Output: diagnostics on stderr and an exit code: 0 success
//! (warnings allowed), 1 the model has errors, 2 usage or I/O error.
//!
//! Invariant: this crate only parses arguments, calls `causa-ide` and prints;
//! it holds no compiler logic. Nothing is written to stdout by `check`.

mod check;
mod codegen;
mod coverage;
mod flatten;
mod fmt;
mod html_report;
mod render;
mod simulate;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

// The compiler allocates many small AST and IR nodes; mimalloc makes parse +
// lower of the MSL markedly faster than the system allocator.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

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
    /// Flatten a model and print it as Base Modelica text.
    #[command(
        after_help = "Exit status: 0 flattened, 1 the model has errors, 2 usage or I/O error."
    )]
    Flatten(flatten::FlattenArgs),
    /// Simulate a model and write its result (CSV on stdout, or -o FILE).
    #[command(
        after_help = "Exit status: 0 simulated, 1 the model has errors or the simulation failed, 2 usage or I/O error."
    )]
    Simulate(simulate::SimulateArgs),
    /// Generate code for another ecosystem (CasADi, SymPy, JAX, Base Modelica) from a model.
    #[command(
        after_help = "Exit status: 0 generated, 1 the model has errors or the target cannot express it, 2 usage or I/O error."
    )]
    Codegen(codegen::CodegenArgs),
    /// Measure MSL example coverage per phase (table on stdout, JSON with --json).
    Coverage(coverage::CoverageArgs),
    /// Format Modelica files in place (or, with --check, list those that would change).
    #[command(
        after_help = "Exit status: 0 formatted (or, with --check, nothing to change), 1 files would change or have syntax errors, 2 usage or I/O error."
    )]
    Fmt(fmt::FmtArgs),
    /// Run the language server (LSP over stdio; stdout carries only protocol traffic).
    #[command(
        after_help = "Library roots: the `causa.libraries` setting, the workspace folders, then MODELICAPATH."
    )]
    Lsp,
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
        Command::Flatten(args) => flatten::run(args).into(),
        Command::Simulate(args) => simulate::run(args).into(),
        Command::Codegen(args) => codegen::run(args).into(),
        Command::Coverage(args) => coverage::run(args).into(),
        Command::Fmt(args) => fmt::run(args).into(),
        Command::Lsp => causa_server::run_stdio(),
    }
}
