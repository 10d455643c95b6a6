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
    #[arg(long, value_name = "TARGET", required_unless_present_any = ["list", "eval_rhs", "time_rhs"])]
    target: Option<String>,

    /// Write the files into this directory (created if missing) instead of stdout.
    #[arg(short = 'o', value_name = "DIR")]
    output: Option<PathBuf>,

    /// List the targets and exit.
    #[arg(long)]
    list: bool,

    /// Instead of generating code, evaluate the right-hand side natively
    /// (through the simulator, not a template) at the points of this JSON
    /// file, `[{"time": t, "<name>": value, ...}, ...]`, and print
    /// `{"states": [...], "xdot": [[...], ...], "uncertainty": [[...], ...]}`
    /// (per point and state, the absolute uncertainty of a `der(x)`: solved
    /// from a residual form, what its rounding and Newton left; of an
    /// explicit ODE, twice the running error bound of its evaluation;
    /// null if unknown): the reference the consumer tests compare
    /// generated code with.
    #[arg(long, value_name = "POINTS.json", conflicts_with_all = ["target", "list"])]
    eval_rhs: Option<PathBuf>,

    /// Instead of generating code, time N native evaluations of the
    /// right-hand side at the start point (the JIT, then the interpreter),
    /// or of the residual form F(t, x, xdot, y) for a model with algebraic
    /// loops, and print `{"states": n, "instructions": k, "ns_per_call":
    /// {...}, "form": "ode"|"residual", "point": {...}, "values": [...]}`:
    /// what `bench/jit_vs_gcc.py` compares with the embedded-C target.
    #[arg(long, value_name = "N", conflicts_with_all = ["target", "list", "eval_rhs"])]
    time_rhs: Option<usize>,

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
    if args.target.is_none() && args.eval_rhs.is_none() && args.time_rhs.is_none() {
        return usage_error("give --target TARGET (see --list)");
    }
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
    if let Some(points) = &args.eval_rhs {
        return eval_rhs(&mut host, &mut flattener, file, &model, points, args.format);
    }
    if let Some(n) = args.time_rhs {
        return match codegen::time_native_rhs(&mut host, &mut flattener, file, &model, n) {
            Ok(t) => {
                let per: serde_json::Map<String, serde_json::Value> = t
                    .backends
                    .iter()
                    .map(|(name, ns)| (name.clone(), serde_json::json!(ns)))
                    .collect();
                let json = serde_json::json!({
                    "states": t.states,
                    "instructions": t.instructions,
                    "ns_per_call": per,
                    "form": t.form,
                    "state_names": t.state_names,
                    "unknown_names": t.unknown_names,
                    "point": {"x": t.x, "xdot": t.xdot, "y": t.y},
                    "values": t.values,
                });
                let _ = writeln!(std::io::stdout(), "{json}");
                Exit::Ok
            }
            Err(diagnostics) => {
                let printer = render::Printer::new(host.db(), args.format);
                for d in &diagnostics {
                    printer.print(d);
                }
                Exit::ModelErrors
            }
        };
    }
    let target = args.target.as_deref().unwrap_or_default();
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
    if let Some(built) = codegen::package(target, &files) {
        let Some(dir) = &args.output else {
            return usage_error(format_args!(
                "target `{target}` builds an archive: give -o DIR"
            ));
        };
        let package = match built {
            Ok(p) => p,
            Err(e) => return usage_error(e),
        };
        #[allow(
            clippy::disallowed_methods,
            reason = "the CLI writes the archive it was asked to"
        )]
        let written = std::fs::create_dir_all(dir)
            .and_then(|()| std::fs::write(dir.join(&package.name), &package.bytes));
        if let Err(e) = written {
            return usage_error(format_args!("{}: {e}", dir.join(&package.name).display()));
        }
        if !codegen::keeps_files(target) {
            return Exit::Ok;
        }
    }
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
                if let Some(parent) = path.parent()
                    && let Err(e) = std::fs::create_dir_all(parent)
                {
                    return usage_error(format_args!("{}: {e}", parent.display()));
                }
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

/// `--eval-rhs POINTS.json`.
fn eval_rhs(
    host: &mut causa_ide::AnalysisHost,
    flattener: &mut Flattener,
    file: Option<causa_base::FileId>,
    model: &str,
    points: &std::path::Path,
    format: Format,
) -> Exit {
    #[allow(
        clippy::disallowed_methods,
        reason = "the CLI reads the points file it was given"
    )]
    let text = match std::fs::read_to_string(points) {
        Ok(t) => t,
        Err(e) => return usage_error(format_args!("{}: {e}", points.display())),
    };
    let parsed: Vec<serde_json::Map<String, serde_json::Value>> = match serde_json::from_str(&text)
    {
        Ok(p) => p,
        Err(e) => return usage_error(format_args!("{}: {e}", points.display())),
    };
    let mut list = Vec::new();
    for object in parsed {
        let mut point = codegen::Point::default();
        for (name, value) in object {
            let Some(v) = value.as_f64() else {
                return usage_error(format_args!(
                    "{}: `{name}` is not a number",
                    points.display()
                ));
            };
            if name == "time" {
                point.time = v;
            } else {
                point.values.push((name, v));
            }
        }
        list.push(point);
    }
    let result = codegen::native_rhs(host, flattener, file, model, &list);
    let printer = render::Printer::new(host.db(), format);
    match result {
        Ok(rhs) => {
            let json = serde_json::json!({
                "states": rhs.states,
                "xdot": rhs.xdot,
                "uncertainty": rhs.uncertainty,
            });
            let _ = writeln!(std::io::stdout(), "{json}");
            Exit::Ok
        }
        Err(diagnostics) => {
            for d in &diagnostics {
                printer.print(d);
            }
            Exit::ModelErrors
        }
    }
}
