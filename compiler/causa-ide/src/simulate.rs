//! Simulation in the session: flatten (through [`Flattener`]) →
//! `causa_dae::build_dae` → `causa_solve::lower` → `causa_sim::simulate`,
//! timing each phase with the DESIGN.md phase names (`parse`, `flatten`,
//! `dae`, `solve`, `init`, `simulate`) and keeping what is known when a
//! phase fails, for `causa simulate --report`.
//!
//! Invariant: phases never call each other; this module chains them.

use crate::flatten::Flattener;
use crate::host::AnalysisHost;
use causa_base::{Diagnostic, FileId, Span, codes};
use causa_ir::{dae, solve};
use causa_sim::exec::BackendKind;
use causa_sim::functions::Registry;
use causa_sim::{SimConfig, SimStats};

// The CLI depends on this crate only (STYLE.md): the result type and the
// method choice it needs come through here.
pub use causa_sim::{Method, SimResult};
use std::time::Instant;

/// Options of one run; `None` takes the experiment annotation, then the
/// DESIGN.md defaults (0..1 s, 500 intervals, 1e-6).
#[derive(Clone, Debug, Default)]
pub struct SimulateOptions {
    pub start: Option<f64>,
    pub stop: Option<f64>,
    pub interval: Option<f64>,
    pub tolerance: Option<f64>,
    pub method: Method,
    pub interpreter: bool,
    /// The wall-time limit of the whole run, from flattening to the end of
    /// the integration: compiling the programs, the initialization and the
    /// integration stop at it; flattening and the DAE phase are not
    /// interrupted, and what they spent is taken from the later phases.
    pub wall_limit: Option<std::time::Duration>,
    /// Set to stop initialization or integration early (an editor's
    /// cancellation); the run then fails with "the run was cancelled".
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Where the run may write files (`Streams.writeRealMatrix`; relative
    /// names are relative to it, as to a simulation executable's working
    /// directory). `None`: no writes (DESIGN.md, Trust: only a trusted run
    /// writes).
    pub write_dir: Option<std::path::PathBuf>,
}

/// One phase of the run.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseTime {
    pub phase: &'static str,
    pub ok: bool,
    pub seconds: f64,
}

/// Sizes known after the DAE phase.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sizes {
    pub scalar_equations: usize,
    pub states: usize,
    pub algebraics: usize,
    pub discrete: usize,
    pub parameters: usize,
    pub zero_crossings: usize,
}

/// The outcome of [`simulate`].
#[derive(Default)]
pub struct SimulationRun {
    pub phases: Vec<PhaseTime>,
    pub sizes: Option<Sizes>,
    pub stats: Option<SimStats>,
    pub result: Option<SimResult>,
    /// Parameter names and values (for MAT files).
    pub parameters: Vec<(String, f64)>,
    pub diagnostics: Vec<Diagnostic>,
    /// The phase that failed and its first error.
    pub error: Option<(&'static str, Diagnostic)>,
    /// The time span and tolerance used.
    pub config: Option<SimConfig>,
    pub dae: Option<dae::Dae>,
    pub model: Option<solve::Model>,
}

impl SimulationRun {
    pub fn ok(&self) -> bool {
        self.error.is_none() && self.result.is_some()
    }

    /// The `causa simulate --report` summary (DESIGN.md) without the
    /// invocation's fields (`causa_version`, `model`) and without file
    /// positions in `error`, which the caller adds where it has them:
    /// `phases`, `sizes`, `solver`, `experiment` (the span and tolerance
    /// used) and `error`.
    pub fn summary_json(&self) -> serde_json::Value {
        use serde_json::json;
        let phases: Vec<serde_json::Value> = self
            .phases
            .iter()
            .map(|p| json!({"phase": p.phase, "ok": p.ok, "seconds": p.seconds}))
            .collect();
        let mut v = json!({ "ok": self.ok(), "phases": phases });
        if let Some(s) = &self.sizes {
            v["sizes"] = json!({
                "scalar_equations": s.scalar_equations,
                "states": s.states,
                "algebraics": s.algebraics,
                "discrete": s.discrete,
                "parameters": s.parameters,
                "zero_crossings": s.zero_crossings,
            });
        }
        if let Some(c) = &self.config {
            // What a side-by-side run must repeat to do the same work.
            v["experiment"] = json!({
                "start": c.start,
                "stop": c.stop,
                "interval": c.interval,
                "tolerance": c.tolerance,
            });
        }
        if let Some(s) = &self.stats {
            v["solver"] = json!({
                "method": s.method,
                "backend": s.backend,
                "steps": s.steps,
                "rhs_evals": s.rhs_evals,
                "jacobian_evals": s.jvp_evals,
                "events": s.events,
            });
            if let Some((t, why)) = &s.method_switch {
                v["solver"]["method_switch"] = json!({"time": t, "reason": why});
            }
        }
        if let Some((phase, d)) = &self.error {
            v["error"] = json!({"phase": phase, "code": d.code.as_str(), "message": d.message});
        }
        v
    }

    fn phase(&mut self, phase: &'static str, ok: bool, since: Instant) {
        self.phases.push(PhaseTime {
            phase,
            ok,
            seconds: since.elapsed().as_secs_f64(),
        });
    }

    fn fail(&mut self, phase: &'static str, since: Instant) {
        self.phase(phase, false, since);
        let first = self.diagnostics.iter().find(|d| d.is_error()).cloned();
        self.error = Some((
            phase,
            first.unwrap_or_else(|| {
                Diagnostic::new(
                    codes::EX001,
                    causa_base::Severity::Error,
                    format!("the {phase} phase failed"),
                    None,
                )
            }),
        ));
    }
}

fn sim_error(e: causa_sim::SimError, fallback: Option<Span>) -> Diagnostic {
    Diagnostic::new(
        codes::EX001,
        causa_base::Severity::Error,
        e.to_string(),
        e.span.or(fallback),
    )
}

/// The run's notes as diagnostics: assertion warnings (`WX001`) and the
/// `terminate` that ended it (`IX001`, MLS 8.3.7/8.3.8).
pub fn note_diagnostics(stats: &causa_sim::SimStats) -> Vec<Diagnostic> {
    stats
        .notes
        .iter()
        .map(|n| match n.kind {
            causa_sim::NoteKind::Warning => Diagnostic::new(
                codes::WX001,
                causa_base::Severity::Warning,
                format!("assertion warning: {} at time {}", n.message, n.time),
                n.span,
            ),
            causa_sim::NoteKind::Terminated => Diagnostic::new(
                codes::IX001,
                causa_base::Severity::Info,
                format!("terminated: {} at time {}", n.message, n.time),
                n.span,
            ),
        })
        .collect()
}

/// The assertions of `model` that have no Solver IR translation: they are
/// not checked during the run (a warning, never a silent pass).
fn unchecked_assertions(model: &causa_ir::solve::Model) -> Vec<Diagnostic> {
    model
        .assertions
        .iter()
        .filter(|a| !a.checked)
        .map(|a| {
            Diagnostic::new(
                codes::WX001,
                causa_base::Severity::Warning,
                format!(
                    "this assertion is not checked during simulation (its condition has no solver translation): {}",
                    a.message
                ),
                a.span,
            )
        })
        .collect()
}

/// Flattens, builds the DAE, lowers and simulates `model`. `file` is a
/// standalone file already added to `flattener` (its parse is timed).
pub fn simulate(
    host: &mut AnalysisHost,
    flattener: &mut Flattener,
    file: Option<FileId>,
    model: &str,
    options: &SimulateOptions,
) -> SimulationRun {
    let mut run = SimulationRun::default();
    let t = Instant::now();
    let deadline = options.wall_limit.map(|l| t + l);
    // The part of the limit left to a phase that can stop at it.
    let remaining = || deadline.map(|d| d.saturating_duration_since(Instant::now()));
    if let Some(file) = file {
        let analysis = host.analysis().file(file);
        run.diagnostics.extend(analysis.diagnostics.iter().cloned());
        if analysis.diagnostics.iter().any(Diagnostic::is_error) {
            run.fail("parse", t);
            return run;
        }
    }
    run.phase("parse", true, t);

    let t = Instant::now();
    let flat = flattener.flatten(host, model);
    run.diagnostics.extend(flat.diagnostics.iter().cloned());
    let Some(flat_model) = flat.model.as_ref().filter(|_| !flat.has_errors()) else {
        run.fail("flatten", t);
        return run;
    };
    run.phase("flatten", true, t);

    let t = Instant::now();
    let model_file = host.db().path(flat_model.span.file).to_path_buf();
    let table_files = crate::table_files::LoaderFiles::for_session(host, Some(&model_file));
    let config = causa_dae::Config {
        table_files: Some(causa_dae::TableFiles(std::sync::Arc::new(table_files))),
        start_time: options.start,
    };
    let (dae, diagnostics) = causa_dae::build_dae(flat_model, &config);
    run.diagnostics.extend(diagnostics);
    let Some(dae) = dae else {
        run.fail("dae", t);
        return run;
    };
    run.sizes = Some(Sizes {
        scalar_equations: dae.equations.len(),
        states: dae.count(dae::Role::State),
        algebraics: dae.count(dae::Role::Algebraic),
        discrete: dae.count(dae::Role::Discrete),
        parameters: dae.count(dae::Role::Parameter),
        zero_crossings: dae.zero_crossings.len(),
    });
    run.phase("dae", true, t);
    if std::env::var("CAUSA_DUMP").is_ok_and(|v| v.split(',').any(|s| s == "dae")) {
        eprintln!("{dae}");
    }

    let t = Instant::now();
    let lowered = causa_solve::lower(&dae, &causa_solve::Config::default());
    let model_ir = match lowered {
        Ok(m) => m,
        Err(diagnostics) => {
            run.diagnostics.extend(diagnostics);
            run.dae = Some(dae);
            run.fail("solve", t);
            return run;
        }
    };
    run.phase("solve", true, t);
    run.diagnostics.extend(unchecked_assertions(&model_ir));
    if std::env::var("CAUSA_DUMP").is_ok_and(|v| v.split(',').any(|s| s == "solve")) {
        eprintln!("{model_ir}");
    }
    run.parameters = model_ir
        .parameters
        .iter()
        .map(|p| (p.name.clone(), p.start))
        .collect();

    let e = &dae.experiment;
    let start = options.start.or(e.start_time).unwrap_or(0.0);
    let stop = options.stop.or(e.stop_time).unwrap_or(1.0);
    let interval = options
        .interval
        .or(e.interval)
        .unwrap_or((stop - start) / 500.0);
    let tolerance = options.tolerance.or(e.tolerance).unwrap_or(1e-6);
    let config = SimConfig {
        start,
        stop,
        interval: (interval > 0.0).then_some(interval),
        tolerance,
        method: options.method,
        backend: if options.interpreter {
            BackendKind::Interpreter
        } else {
            BackendKind::Jit
        },
        wall_limit: options.wall_limit,
        cancel: options.cancel.clone(),
        ..SimConfig::default()
    };
    run.config = Some(config.clone());
    let mut registry = Registry::new();
    if let Some(dir) = &options.write_dir {
        let files =
            crate::table_files::LoaderFiles::for_session(host, Some(&model_file)).writing_to(dir);
        registry = registry.with_files(causa_extfun::SharedFiles(std::sync::Arc::new(files)));
    }

    // Initialization: the initial event iteration and consistent
    // algebraics, on the interpreter, without integrating.
    let t = Instant::now();
    let init = SimConfig {
        stop: start,
        backend: BackendKind::Interpreter,
        wall_limit: remaining(),
        ..config.clone()
    };
    if let Err(err) = causa_sim::simulate(&model_ir, &registry, &init) {
        run.diagnostics.push(sim_error(err, Some(dae.span)));
        run.dae = Some(dae);
        run.model = Some(model_ir);
        run.fail("init", t);
        return run;
    }
    run.phase("init", true, t);

    let t = Instant::now();
    let config = SimConfig {
        wall_limit: remaining(),
        ..config
    };
    match causa_sim::simulate(&model_ir, &registry, &config) {
        Ok((result, stats)) => {
            run.diagnostics.extend(note_diagnostics(&stats));
            run.result = Some(result);
            run.stats = Some(stats);
            run.phase("simulate", true, t);
        }
        Err(err) => {
            run.diagnostics.push(sim_error(err, Some(dae.span)));
            run.fail("simulate", t);
        }
    }
    run.dae = Some(dae);
    run.model = Some(model_ir);
    run
}
