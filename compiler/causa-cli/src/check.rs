//! `causa check [FILE...] [--model NAME] [--stage STAGE] [--format FORMAT] [--lib DIR]...`
//!
//! What is checked:
//! - every `FILE`;
//! - with `--model A.B.C`: the files that store the class and its enclosing
//!   packages, found in the library roots, unless a `FILE` defines `A`;
//! - with neither: every file of every library named by `--lib`.
//!
//! Library roots are the `--lib` directories, in order, then `MODELICAPATH`.

use crate::render::{self, Format};
use crate::{Exit, usage_error};
use causa_base::Severity;
use causa_ide::{AnalysisHost, CheckReport, FsLoader, LibraryRoots, library};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Args)]
pub struct CheckArgs {
    /// Modelica files to check.
    #[arg(value_name = "FILE")]
    files: Vec<PathBuf>,

    /// The model to check, by qualified name (`A.B.C`); looked up in FILE
    /// arguments first, then in the library roots.
    #[arg(long, value_name = "NAME")]
    model: Option<String>,

    /// How far to compile. Only `parse` (parse and build the AST) works in
    /// this build.
    #[arg(long, value_enum, default_value_t = Stage::Parse)]
    stage: Stage,

    /// How to print diagnostics on stderr.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    format: Format,

    /// A library root, or one package directory (holding `package.mo`).
    /// Repeatable; searched before MODELICAPATH. Without FILE or --model,
    /// every file of these libraries is checked.
    #[arg(long = "lib", value_name = "DIR")]
    libs: Vec<PathBuf>,
}

/// The phases `check` can stop after (DESIGN.md phase names).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Stage {
    Parse,
    Flatten,
    Dae,
    Solve,
}

impl Stage {
    fn name(self) -> &'static str {
        match self {
            Stage::Parse => "parse",
            Stage::Flatten => "flatten",
            Stage::Dae => "dae",
            Stage::Solve => "solve",
        }
    }
}

pub fn run(args: CheckArgs) -> Exit {
    if !matches!(args.stage, Stage::Parse | Stage::Flatten) {
        return usage_error(format_args!(
            "`--stage {}` is not implemented yet in this build; only `parse` and `flatten` are",
            args.stage.name()
        ));
    }
    let loader = Arc::new(FsLoader);
    let mut roots = LibraryRoots::new();
    for dir in &args.libs {
        if let Err(error) = roots.add_dir(&*loader, dir) {
            return usage_error(format_args!("--lib: {error}"));
        }
    }
    if let Some(path) = std::env::var_os("MODELICAPATH") {
        roots.add_modelicapath(&path);
    }
    let mut host = AnalysisHost::new(loader.clone(), roots);

    let mut report = CheckReport::default();
    if args.files.is_empty() && args.model.is_none() {
        if args.libs.is_empty() {
            return usage_error("nothing to check: give FILE..., --model NAME or --lib DIR");
        }
        for dir in &args.libs {
            let packages = match library::packages_in_dir(&*loader, dir) {
                Ok(packages) => packages,
                Err(error) => return usage_error(error),
            };
            if packages.is_empty() {
                return usage_error(format_args!(
                    "`{}` holds no Modelica package (no `package.mo`, no `*.mo` file)",
                    dir.display()
                ));
            }
            for package in &packages {
                report.merge(host.check_library(package));
            }
        }
    } else {
        report.merge(host.check_paths(&args.files));
        if let Some(model) = &args.model
            && !defined_in_files(&host, &report, model)
        {
            match host.check_class(model) {
                Some(found) => report.merge(found),
                None => {
                    if !args.files.is_empty() {
                        print(&host, &report, args.format);
                    }
                    return usage_error(format_args!(
                        "cannot find model `{model}`: no FILE defines it and no library root holds `{}`",
                        model.split('.').next().unwrap_or(model)
                    ));
                }
            }
        }
    }

    print(&host, &report, args.format);
    if args.stage == Stage::Flatten && report.load_errors.is_empty() && !report.has_errors() {
        // Flatten the model (or, with FILE alone, its single class).
        let mut flattener = causa_ide::Flattener::new();
        for checked in &report.files {
            flattener.add_standalone(checked.file);
        }
        let model = args.model.clone().or_else(|| {
            let names: Vec<String> = report
                .files
                .iter()
                .flat_map(|f| {
                    let a = host.analysis().file(f.file);
                    a.ast.class_names().map(str::to_owned).collect::<Vec<_>>()
                })
                .collect();
            (names.len() == 1).then(|| names[0].clone())
        });
        let Some(model) = model else {
            return usage_error(
                "`--stage flatten` needs --model NAME (or one FILE with one class)",
            );
        };
        let result = flattener.flatten(&mut host, &model);
        let printer = render::Printer::new(host.db(), args.format);
        for d in &result.diagnostics {
            printer.print(d);
        }
        return if result.has_errors() {
            Exit::ModelErrors
        } else {
            Exit::Ok
        };
    }
    if !report.load_errors.is_empty() {
        Exit::Usage
    } else if report.has_errors() {
        Exit::ModelErrors
    } else {
        Exit::Ok
    }
}

/// Whether a checked FILE defines the top-level class of `model`.
fn defined_in_files(host: &AnalysisHost, report: &CheckReport, model: &str) -> bool {
    let top = model.split('.').next().unwrap_or(model);
    let analysis = host.analysis();
    report.files.iter().any(|checked| {
        host.db().file(checked.file).place().is_none()
            && analysis
                .file(checked.file)
                .ast
                .class_names()
                .any(|name| name == top)
    })
}

fn print(host: &AnalysisHost, report: &CheckReport, format: Format) {
    let printer = render::Printer::new(host.db(), format);
    for error in &report.load_errors {
        printer.print_load_error(error);
    }
    for diagnostic in report.diagnostics() {
        printer.print(diagnostic);
    }
    if format == Format::Human {
        eprintln!(
            "checked {}: {}, {}",
            plural(report.modelica_file_count(), "file"),
            plural(report.count(Severity::Error), "error"),
            plural(report.count(Severity::Warning), "warning"),
        );
    }
}

fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}
