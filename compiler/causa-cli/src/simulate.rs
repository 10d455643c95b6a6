//! `causa simulate [FILE] --model NAME [--start T0] [--stop T1] [--interval DT]
//! [--tolerance TOL] [--solver auto|bdf|esdirk|rk45] [--no-jit]
//! [-o RESULT.csv|.mat|.json] [--signals a,b] [--report REPORT.json]
//! [--html REPORT.html [--plot a,b | --plot-all]]` (DESIGN.md "The command
//! line"). Without `-o` the CSV goes to stdout. Diagnostics go to stderr;
//! `--report` and `--html` are written also on failure. The JSON result is
//! the webview payload (`causa_ide::results`, `webview/README.md`).

use crate::flatten::{load_model, session};
use crate::html_report::{self, PlotChoice};
use crate::render::{self, Format};
use crate::{Exit, usage_error};
use causa_ide::simulate::{SimulateOptions, SimulationRun};
use causa_ide::{Flattener, SourceDb};
use clap::{Args, ValueEnum};
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Solver {
    Auto,
    Bdf,
    Esdirk,
    Rk45,
}

#[derive(Args)]
pub struct SimulateArgs {
    /// A Modelica file to load first (its classes are visible by name).
    #[arg(value_name = "FILE")]
    file: Option<PathBuf>,

    /// The model to simulate; may be omitted when FILE holds one class.
    #[arg(long, value_name = "NAME")]
    model: Option<String>,

    /// Start time (default: the experiment annotation, else 0).
    #[arg(long, value_name = "T0")]
    start: Option<f64>,

    /// Stop time (default: the experiment annotation, else 1).
    #[arg(long, value_name = "T1")]
    stop: Option<f64>,

    /// Output interval (default: the experiment annotation, else 500 intervals).
    #[arg(long, value_name = "DT")]
    interval: Option<f64>,

    /// Relative tolerance (default: the experiment annotation, else 1e-6).
    #[arg(long, value_name = "TOL")]
    tolerance: Option<f64>,

    /// Integration method.
    #[arg(long, value_enum, default_value_t = Solver::Auto)]
    solver: Solver,

    /// Run the programs on the interpreter instead of the Cranelift JIT.
    #[arg(long)]
    no_jit: bool,

    /// Stop with an error when the run takes longer than this many seconds
    /// of wall time from flattening on (compiling, initialization and
    /// integration stop at it; flattening and the DAE phase count but are
    /// not interrupted).
    #[arg(long, value_name = "SECONDS")]
    wall_limit: Option<f64>,

    /// Result file: `.csv`, `.mat` (v4, Dymola/OpenModelica layout) or `.json`.
    #[arg(short = 'o', value_name = "RESULT")]
    output: Option<PathBuf>,

    /// Only these signals (comma-separated Modelica names), besides time.
    #[arg(long, value_name = "a,b,...", value_delimiter = ',')]
    signals: Vec<String>,

    /// Write a JSON report (phases, timings, sizes, solver statistics, error).
    #[arg(long, value_name = "REPORT.json")]
    report: Option<PathBuf>,

    /// Write a self-contained HTML report (summary, SVG plots, parameters).
    #[arg(long, value_name = "REPORT.html")]
    html: Option<PathBuf>,

    /// The signals the HTML report plots (default: the states, at most 24).
    #[arg(long, value_name = "a,b,...", value_delimiter = ',', requires = "html")]
    plot: Vec<String>,

    /// Plot every signal in the HTML report (parameters excepted).
    #[arg(long, requires = "html", conflicts_with = "plot")]
    plot_all: bool,

    /// How to print diagnostics on stderr.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    format: Format,

    /// A library root, or one package directory. Repeatable; searched
    /// before MODELICAPATH.
    #[arg(long = "lib", value_name = "DIR")]
    libs: Vec<PathBuf>,
}

#[allow(
    clippy::disallowed_methods,
    reason = "the CLI writes the files it was asked to"
)]
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Exit> {
    std::fs::write(path, bytes).map_err(|e| usage_error(format_args!("{}: {e}", path.display())))
}

pub fn run(args: SimulateArgs) -> Exit {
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
        "simulate",
    ) {
        Ok(found) => found,
        Err(e) => return e,
    };
    let options = SimulateOptions {
        start: args.start,
        stop: args.stop,
        interval: args.interval,
        tolerance: args.tolerance,
        method: match args.solver {
            Solver::Auto => causa_ide::simulate::Method::Auto,
            Solver::Bdf => causa_ide::simulate::Method::Bdf,
            Solver::Esdirk => causa_ide::simulate::Method::Esdirk34,
            Solver::Rk45 => causa_ide::simulate::Method::Rk45,
        },
        interpreter: args.no_jit,
        // A command-line run is trusted: files a model writes
        // (`Streams.writeRealMatrix`) go to the working directory.
        write_dir: Some(std::path::PathBuf::from(".")),
        wall_limit: args
            .wall_limit
            .filter(|s| s.is_finite() && *s > 0.0)
            .map(std::time::Duration::from_secs_f64),
        cancel: None,
    };
    let run = causa_ide::simulate::simulate(&mut host, &mut flattener, file, &model, &options);
    let printer = render::Printer::new(host.db(), args.format);
    for d in &run.diagnostics {
        printer.print(d);
    }
    let summary = report(&run, &model, host.db());
    if let Some(path) = &args.report {
        let text = serde_json::to_string_pretty(&summary)
            .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        if let Err(e) = write_file(path, text.as_bytes()) {
            return e;
        }
    }
    // Units and descriptions come from the flat model (cached by the run).
    let flat = flattener.flatten(&mut host, &model);
    if let Some(path) = &args.html {
        let choice = if args.plot_all {
            PlotChoice::All
        } else if args.plot.is_empty() {
            PlotChoice::Default
        } else {
            PlotChoice::Chosen(args.plot.clone())
        };
        let input = html_report::input(&run, &model, &summary, Some(&flat));
        let html = match html_report::render(&input, &choice) {
            Ok(html) => html,
            Err(e) => return usage_error(e),
        };
        if let Err(e) = write_file(path, html.as_bytes()) {
            return e;
        }
    }
    let Some(result) = &run.result else {
        return Exit::ModelErrors;
    };
    let result = if args.signals.is_empty() {
        result.clone()
    } else {
        let mut cols = Vec::new();
        for s in &args.signals {
            match result.names.iter().position(|n| n == s) {
                Some(j) => cols.push(j),
                None => return usage_error(format_args!("--signals: no signal named `{s}`")),
            }
        }
        let mut narrowed = causa_ide::simulate::SimResult::new(
            cols.iter().map(|&j| result.names[j].clone()).collect(),
        );
        for k in 0..result.len() {
            let row = result.row(k);
            let picked: Vec<f64> = cols.iter().map(|&j| row[j]).collect();
            narrowed.push(result.time[k], &picked);
        }
        narrowed
    };
    let ext = args
        .output
        .as_ref()
        .and_then(|p| p.extension())
        .and_then(|e| e.to_str())
        .unwrap_or("csv")
        .to_ascii_lowercase();
    if !matches!(ext.as_str(), "csv" | "mat" | "json") {
        return usage_error(format_args!("-o: unknown result format `.{ext}`"));
    }
    // Streamed through a buffer: a 1,700-signal result on a 15,001-point
    // grid is a 1.3 GB CSV, which is not built in memory first.
    let write = |w: &mut dyn Write| -> std::io::Result<()> {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, w);
        match ext.as_str() {
            "csv" => result.write_csv(&mut w)?,
            "mat" => result.write_mat(&run.parameters, &mut w)?,
            _ => {
                let payload =
                    causa_ide::results::payload(&run, &result, &model, flat.model.as_ref());
                serde_json::to_writer(&mut w, &payload).map_err(std::io::Error::other)?;
            }
        }
        w.flush()
    };
    match &args.output {
        Some(path) => {
            #[allow(
                clippy::disallowed_methods,
                reason = "the CLI writes the result file it was asked to"
            )]
            let written = std::fs::File::create(path).and_then(|mut f| write(&mut f));
            if let Err(e) = written {
                return usage_error(format_args!("{}: {e}", path.display()));
            }
        }
        None => {
            let _ = write(&mut std::io::stdout().lock());
        }
    }
    Exit::Ok
}

/// The DESIGN.md report: the run's summary with the invocation and the
/// error's file position.
fn report(run: &SimulationRun, model: &str, db: &SourceDb) -> Value {
    let mut v = json!({
        "causa_version": env!("CARGO_PKG_VERSION"),
        "model": model,
    });
    if let (Value::Object(head), Value::Object(summary)) = (&mut v, run.summary_json()) {
        head.extend(summary);
    }
    if let Some((_, d)) = &run.error {
        let e = &mut v["error"];
        if let Some(span) = d.span {
            let text: &str = db.text(span.file);
            let offset = (span.start as usize).min(text.len());
            let lc = db.line_index(span.file).line_col(offset);
            let line_start = offset.saturating_sub(lc.col as usize);
            let column = text
                .get(line_start..offset)
                .map_or(lc.col as usize, |s| s.chars().count())
                + 1;
            e["file"] = json!(db.path(span.file).display().to_string());
            e["line"] = json!(lc.line + 1);
            e["column"] = json!(column);
        }
    }
    v
}
