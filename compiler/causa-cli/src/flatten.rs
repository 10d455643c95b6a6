//! `causa flatten [FILE] --model NAME [-o OUT.mo] [--lib DIR]...`: prints the
//! flat model as Base Modelica text (stdout, or OUT.mo); diagnostics go to
//! stderr.

use crate::render::{self, Format};
use crate::{Exit, usage_error};
use causa_ide::{AnalysisHost, Flattener, FsLoader, LibraryRoots};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Args)]
pub struct FlattenArgs {
    /// A Modelica file to load first (its classes are visible by name).
    #[arg(value_name = "FILE")]
    file: Option<PathBuf>,

    /// The model to flatten, by qualified name; may be omitted when FILE
    /// holds exactly one class.
    #[arg(long, value_name = "NAME")]
    model: Option<String>,

    /// Write the Base Modelica text to this file instead of stdout.
    #[arg(short = 'o', value_name = "OUT.mo")]
    output: Option<PathBuf>,

    /// How to print diagnostics on stderr.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    format: Format,

    /// A library root, or one package directory. Repeatable; searched
    /// before MODELICAPATH.
    #[arg(long = "lib", value_name = "DIR")]
    libs: Vec<PathBuf>,
}

/// A session with the `--lib` roots and `MODELICAPATH`.
pub fn session(libs: &[PathBuf]) -> Result<AnalysisHost, Exit> {
    let loader = Arc::new(FsLoader);
    let mut roots = LibraryRoots::new();
    for dir in libs {
        if let Err(error) = roots.add_dir(&*loader, dir) {
            return Err(usage_error(format_args!("--lib: {error}")));
        }
    }
    if let Some(path) = std::env::var_os("MODELICAPATH") {
        roots.add_modelicapath(&path);
    }
    Ok(AnalysisHost::new(loader, roots))
}

/// Loads FILE, if given, as a standalone file, and names the model: `--model`,
/// or else the one class FILE holds. `what` is the command's verb, for the
/// usage message.
pub fn load_model(
    host: &mut AnalysisHost,
    flattener: &mut Flattener,
    file: Option<&std::path::Path>,
    model: Option<&str>,
    what: &str,
) -> Result<(Option<causa_base::FileId>, String), Exit> {
    let mut model = model.map(str::to_owned);
    let mut id = None;
    if let Some(path) = file {
        let file = host.load_file(path).map_err(usage_error)?;
        flattener.add_standalone(file);
        id = Some(file);
        if model.is_none() {
            let analysis = host.analysis().file(file);
            let names: Vec<&str> = analysis.ast.class_names().collect();
            match names.as_slice() {
                [one] => model = Some((*one).to_owned()),
                _ => return Err(usage_error("FILE holds several classes: give --model NAME")),
            }
        }
    }
    match model {
        Some(model) => Ok((id, model)),
        None => Err(usage_error(format_args!(
            "nothing to {what}: give --model NAME (and optionally FILE)"
        ))),
    }
}

pub fn run(args: FlattenArgs) -> Exit {
    let mut host = match session(&args.libs) {
        Ok(h) => h,
        Err(e) => return e,
    };
    let mut flattener = Flattener::new();
    let mut model = args.model.clone();
    if let Some(path) = &args.file {
        let file = match host.load_file(path) {
            Ok(f) => f,
            Err(error) => return usage_error(error),
        };
        flattener.add_standalone(file);
        let analysis = host.analysis().file(file);
        let printer = render::Printer::new(host.db(), args.format);
        let mut errors = false;
        for d in &analysis.diagnostics {
            printer.print(d);
            errors |= d.is_error();
        }
        if errors {
            return Exit::ModelErrors;
        }
        if model.is_none() {
            let names: Vec<&str> = analysis.ast.class_names().collect();
            match names.as_slice() {
                [one] => model = Some((*one).to_owned()),
                _ => return usage_error("FILE holds several classes: give --model NAME"),
            }
        }
    }
    let Some(model) = model else {
        return usage_error("nothing to flatten: give --model NAME (and optionally FILE)");
    };
    let result = flattener.flatten(&mut host, &model);
    let printer = render::Printer::new(host.db(), args.format);
    for d in &result.diagnostics {
        printer.print(d);
    }
    if result.has_errors() {
        return Exit::ModelErrors;
    }
    let Some(flat) = &result.model else {
        return Exit::ModelErrors;
    };
    let text = flat.to_string();
    match &args.output {
        Some(path) =>
        {
            #[allow(
                clippy::disallowed_methods,
                reason = "the CLI writes the file it was asked to"
            )]
            if let Err(e) = std::fs::write(path, text) {
                return usage_error(format_args!("{}: {e}", path.display()));
            }
        }
        None => {
            let _ = std::io::stdout().write_all(text.as_bytes());
        }
    }
    Exit::Ok
}
