//! `causa codegen [FILE] --model NAME --target TARGET [-o DIR]` and
//! `causa codegen --list`: renders a model through one target's templates
//! and writes `<M>.py` (etc.) into DIR, or prints a single file on stdout.

use crate::flatten::{load_model, session};
use crate::render::{self, Format};
use crate::{Exit, usage_error};
use causa_ide::Flattener;
use causa_ide::codegen;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args)]
pub struct CodegenArgs {
    /// A Modelica file to load first (its classes are visible by name).
    #[arg(value_name = "FILE")]
    file: Option<PathBuf>,

    /// The model, by qualified name; may be omitted when FILE holds exactly one class.
    #[arg(long, value_name = "NAME")]
    model: Option<String>,

    /// The target (see --list).
    #[arg(long, value_name = "TARGET", required_unless_present = "list")]
    target: Option<String>,

    /// Write the files into this directory (created if missing) instead of stdout.
    #[arg(short = 'o', value_name = "DIR")]
    output: Option<PathBuf>,

    /// List the targets and exit.
    #[arg(long)]
    list: bool,

    /// How to print diagnostics on stderr.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    format: Format,

    /// A library root, or one package directory. Repeatable; searched before MODELICAPATH.
    #[arg(long = "lib", value_name = "DIR")]
    libs: Vec<PathBuf>,
}

pub fn run(args: CodegenArgs) -> Exit {
    if args.list {
        let mut out = String::new();
        for (name, description) in codegen::targets() {
            out.push_str(&format!("{name:<16} {description}\n"));
        }
        let _ = std::io::stdout().write_all(out.as_bytes());
        return Exit::Ok;
    }
    let Some(target) = args.target.as_deref() else {
        return usage_error("give --target TARGET (see --list)");
    };
    let mut host = match session(&args.libs) {
        Ok(h) => h,
        Err(e) => return e,
    };
    let mut flattener = Flattener::new();
    let (file, model) = match load_model(
        &mut host,
        &mut flattener,
        args.file.as_deref(),
        args.model.as_deref(),
        "generate",
    ) {
        Ok(found) => found,
        Err(e) => return e,
    };
    let Some(run) = codegen::codegen(&mut host, &mut flattener, file, &model, target) else {
        return usage_error(format_args!(
            "unknown target `{target}` (see `causa codegen --list`)"
        ));
    };
    let printer = render::Printer::new(host.db(), args.format);
    for d in &run.diagnostics {
        printer.print(d);
    }
    let Some(files) = run.files else {
        return Exit::ModelErrors;
    };
    match &args.output {
        Some(dir) =>
        {
            #[allow(
                clippy::disallowed_methods,
                reason = "the CLI writes the files it was asked to"
            )]
            for f in &files {
                if let Err(e) = std::fs::create_dir_all(dir) {
                    return usage_error(format_args!("{}: {e}", dir.display()));
                }
                let path = dir.join(&f.name);
                if let Err(e) = std::fs::write(&path, &f.text) {
                    return usage_error(format_args!("{}: {e}", path.display()));
                }
            }
        }
        None => {
            let mut out = std::io::stdout();
            for f in &files {
                if files.len() > 1 {
                    let _ = writeln!(out, "// ── {} ──", f.name);
                }
                let _ = out.write_all(f.text.as_bytes());
            }
        }
    }
    Exit::Ok
}
