//! Code generation in the session: flatten (through [`Flattener`]) →
//! `causa_dae::build_dae` → `causa_codegen` with the templates embedded in
//! the binary (`templates/<target>/`).
//!
//! Invariant: phases never call each other; this module chains them. It
//! returns the files as text: writing them is the caller's business.

// Building `.fmu` archives (compiler and zip): IO, so here and not in
// causa-codegen.
#[path = "fmu.rs"]
pub mod fmu;

use crate::flatten::Flattener;
use crate::host::AnalysisHost;
use causa_base::{Diagnostic, FileId};
pub use causa_codegen::{OutputFile, TargetSet};

/// A target's name and one-line description, for `causa codegen --list`.
pub fn targets() -> Vec<(String, String)> {
    TargetSet::builtin()
        .targets()
        .iter()
        .map(|t| (t.name.clone(), t.description.clone()))
        .collect()
}

/// When `target` packages its files into an archive (`package = "fmu"` in
/// its `target.toml` options): builds it from the generated `files`
/// (compiling the C sources, see [`crate::fmu`]). `None` for targets whose
/// files are the output.
pub fn package(target: &str, files: &[OutputFile]) -> Option<Result<fmu::Package, String>> {
    let set = TargetSet::builtin();
    let spec = set.try_target(target)?;
    let opt = |k: &str| {
        spec.options
            .get(k)
            .and_then(|v| v.as_str())
            .map(str::to_owned)
    };
    let kind = opt("package")?;
    if kind == "onnx" {
        return Some(onnx_package(spec, files));
    }
    if kind != "fmu" {
        return None;
    }
    // The model identifier is the stem of the source file (`sources/{model}.c`).
    let template = opt("source").unwrap_or_else(|| "sources/{model}.c".to_owned());
    let (prefix, suffix) = template.split_once("{model}").unwrap_or((&template, ""));
    let Some(source) = files
        .iter()
        .find(|f| f.name.starts_with(prefix) && f.name.ends_with(suffix))
    else {
        return Some(Err(format!("target `{target}` rendered no `{template}`")));
    };
    let model_identifier = source.name[prefix.len()..source.name.len() - suffix.len()].to_owned();
    let options = fmu::FmuOptions {
        platform: opt("platform").unwrap_or_else(|| "x86_64-linux".to_owned()),
        source: source.name.clone(),
        model_identifier,
    };
    Some(fmu::build(files, &options))
}

/// `package = "onnx"`: the text in ONNX's textual syntax (option
/// `source`) encoded as the binary `<model>.onnx`.
fn onnx_package(
    spec: &causa_codegen::TargetSpec,
    files: &[OutputFile],
) -> Result<fmu::Package, String> {
    let template = spec
        .options
        .get("source")
        .and_then(|v| v.as_str())
        .unwrap_or("{model}.onnx.txt");
    let (prefix, suffix) = template.split_once("{model}").unwrap_or((template, ""));
    let source = files
        .iter()
        .find(|f| f.name.starts_with(prefix) && f.name.ends_with(suffix))
        .ok_or_else(|| format!("target `{}` rendered no `{template}`", spec.name))?;
    let model = &source.name[prefix.len()..source.name.len() - suffix.len()];
    let bytes =
        causa_codegen::onnx::encode(&source.text).map_err(|e| format!("{}: {e}", source.name))?;
    Ok(fmu::Package {
        name: format!("{model}.onnx"),
        bytes,
        compiler_output: String::new(),
    })
}

/// Whether `target` also writes its rendered files beside the archive
/// [`package`] builds (`keep_files = true` in its options: the `onnx`
/// target keeps the text form of the graph).
pub fn keeps_files(target: &str) -> bool {
    TargetSet::builtin()
        .try_target(target)
        .and_then(|t| t.options.get("keep_files"))
        .and_then(|v| v.as_bool())
        .unwrap_or(false)
}

/// The outcome of [`codegen`]: the files when it succeeded, and every
/// diagnostic of every phase that ran.
#[derive(Default)]
pub struct CodegenRun {
    pub files: Option<Vec<OutputFile>>,
    pub diagnostics: Vec<Diagnostic>,
}

/// Flattens `model`, builds its DAE and renders `target`. `file` is a
/// standalone file already added to `flattener`. `None` for an unknown
/// target name (a usage error, not a model error).
pub fn codegen(
    host: &mut AnalysisHost,
    flattener: &mut Flattener,
    file: Option<FileId>,
    model: &str,
    target: &str,
) -> Option<CodegenRun> {
    let set = TargetSet::builtin();
    let spec = set.try_target(target)?;
    let mut run = CodegenRun::default();
    if let Some(file) = file {
        let analysis = host.analysis().file(file);
        run.diagnostics.extend(analysis.diagnostics.iter().cloned());
        if analysis.diagnostics.iter().any(Diagnostic::is_error) {
            return Some(run);
        }
    }
    let flat = flattener.flatten(host, model);
    run.diagnostics.extend(flat.diagnostics.iter().cloned());
    let Some(flat_model) = flat.model.as_ref().filter(|_| !flat.has_errors()) else {
        return Some(run);
    };
    let (dae, diagnostics) = causa_dae::build_dae(flat_model, &dae_config(host, flat_model));
    run.diagnostics.extend(diagnostics);
    let Some(dae) = dae.filter(|_| !run.diagnostics.iter().any(Diagnostic::is_error)) else {
        return Some(run);
    };
    match set.generate(spec, &dae, Some(flat_model)) {
        Ok(files) => run.files = Some(files),
        Err(diagnostics) => run.diagnostics.extend(diagnostics),
    }
    Some(run)
}

/// The DAE phase's configuration as `causa simulate` has it: the table
/// files of external table objects are read through the session's loader
/// (relative to the model's file, inside it or a library root), so the
/// generated code embeds the same table data as the simulation uses.
fn dae_config(host: &AnalysisHost, flat_model: &causa_ir::flat::Model) -> causa_dae::Config {
    let model_file = host.db().path(flat_model.span.file).to_path_buf();
    let table_files = crate::table_files::LoaderFiles::for_session(host, Some(&model_file));
    causa_dae::Config {
        table_files: Some(causa_dae::TableFiles(std::sync::Arc::new(table_files))),
        start_time: None,
    }
}

/// One point of [`native_rhs`]: values by Modelica name (states, inputs,
/// parameters); names not given keep their start or parameter value.
#[derive(Clone, Debug, Default)]
pub struct Point {
    pub time: f64,
    pub values: Vec<(String, f64)>,
}

/// The native right-hand side at some points: state names, and `der(x)`
/// in state order per point.
#[derive(Clone, Debug, Default)]
pub struct NativeRhs {
    pub states: Vec<String>,
    pub xdot: Vec<Vec<f64>>,
}

/// What [`time_native_rhs`] measured: nanoseconds per evaluation of the
/// right-hand side (or residual) at one point, on each backend.
#[derive(Clone, Debug)]
pub struct RhsTiming {
    pub states: usize,
    pub instructions: usize,
    /// `(backend name, ns per call)`: the JIT (or what it fell back to)
    /// and the interpreter.
    pub backends: Vec<(String, f64)>,
    /// `ode`: the explicit right-hand side `xdot = f(t, x, p, d)`;
    /// `residual`: the Solver IR's residual form `F(t, x, xdot, y_r, p,
    /// d)` of a model with algebraic loops (no explicit ODE form).
    pub form: &'static str,
    /// The state names, and the names of `y_r` (`residual`; empty for `ode`).
    pub state_names: Vec<String>,
    pub unknown_names: Vec<String>,
    /// The point evaluated: `x` (the states' start values), `xdot`
    /// (`residual`: `1e-3 (i + 1)` for state i), `y` (`residual`: the
    /// start values of `y_r`), and the values computed there.
    pub x: Vec<f64>,
    pub xdot: Vec<f64>,
    pub y: Vec<f64>,
    pub values: Vec<f64>,
}

/// Times `n` evaluations of the model's ODE right-hand side, or of its
/// residual form when it has algebraic loops (no explicit ODE form), at one
/// point on the JIT and on the interpreter (the functions it calls bound
/// as for simulation). The benchmark `bench/jit_vs_gcc.py` compares them
/// with the embedded-C target (`M_rhs`, `M_residual`) compiled by `gcc -O2`.
pub fn time_native_rhs(
    host: &mut AnalysisHost,
    flattener: &mut Flattener,
    file: Option<FileId>,
    model: &str,
    n: usize,
) -> Result<RhsTiming, Vec<Diagnostic>> {
    use causa_sim::exec::{BackendKind, Inputs};
    let mut m = lowered(host, flattener, file, model)?;
    let functions = causa_sim::functions::Registry::new()
        .resolve_model(&m)
        .map_err(|e| run_error(&m, e.to_string()))?;
    let x: Vec<f64> = m.states.iter().map(|v| v.start).collect();
    let p: Vec<f64> = m.parameters.iter().map(|v| v.start).collect();
    let d: Vec<f64> = m.discretes.iter().map(|v| v.start).collect();
    let (form, program, xdot, y, unknown_names) = if let Some(ode) = m.ode.take() {
        let y: Vec<f64> = m.algebraics.iter().map(|v| v.start).collect();
        ("ode", ode.rhs, Vec::new(), y, Vec::new())
    } else if let Some(dae) = m.dae.take() {
        let nr = dae
            .n_residual_algebraics
            .map_or(m.algebraics.len(), |k| k as usize);
        let y: Vec<f64> = m.algebraics[..nr].iter().map(|v| v.start).collect();
        let names = m.algebraics[..nr].iter().map(|v| v.name.clone()).collect();
        let xdot = (0..m.states.len()).map(|i| 1e-3 * (i + 1) as f64).collect();
        ("residual", dae.residual, xdot, y, names)
    } else {
        return Err(run_error(
            &m,
            "the model has neither an explicit ODE nor a residual form to evaluate".to_owned(),
        ));
    };
    let fail = |message: String| run_error(&m, message);
    let n_out = program.n_out as usize;
    let mut out = vec![0.0; n_out];
    let mut backends = Vec::new();
    let inputs = Inputs {
        t: 0.0,
        x: &x,
        xdot: &xdot,
        y: &y,
        p: &p,
        d: &d,
        ..Inputs::default()
    };
    for kind in [BackendKind::Jit, BackendKind::Interpreter] {
        let (mut backend, _) = causa_sim::jit::compile(
            std::slice::from_ref(&program),
            functions.clone(),
            kind,
            None,
        )
        .map_err(|e| fail(e.to_string()))?;
        for _ in 0..(n / 10).max(1) {
            backend.eval(0, &inputs, &mut out);
        }
        let start = std::time::Instant::now();
        for _ in 0..n {
            backend.eval(0, std::hint::black_box(&inputs), &mut out);
            std::hint::black_box(&out);
        }
        let ns = start.elapsed().as_nanos() as f64 / n.max(1) as f64;
        backends.push((backend.name().to_owned(), ns));
    }
    Ok(RhsTiming {
        states: m.states.len(),
        instructions: program.insts.len(),
        backends,
        form,
        state_names: m.states.iter().map(|v| v.name.clone()).collect(),
        unknown_names,
        x,
        xdot,
        y,
        values: out,
    })
}

/// An `EX001` error at the model.
fn run_error(m: &causa_ir::solve::Model, message: String) -> Vec<Diagnostic> {
    vec![Diagnostic::new(
        causa_base::codes::EX001,
        causa_base::Severity::Error,
        message,
        m.span,
    )]
}

/// The Solver IR of `model` (front end, DAE, lowering), or the diagnostics.
fn lowered(
    host: &mut AnalysisHost,
    flattener: &mut Flattener,
    file: Option<FileId>,
    model: &str,
) -> Result<causa_ir::solve::Model, Vec<Diagnostic>> {
    let mut diagnostics = Vec::new();
    if let Some(file) = file {
        let analysis = host.analysis().file(file);
        diagnostics.extend(analysis.diagnostics.iter().cloned());
        if analysis.diagnostics.iter().any(Diagnostic::is_error) {
            return Err(diagnostics);
        }
    }
    let flat = flattener.flatten(host, model);
    diagnostics.extend(flat.diagnostics.iter().cloned());
    let Some(flat_model) = flat.model.as_ref().filter(|_| !flat.has_errors()) else {
        return Err(diagnostics);
    };
    let (dae, ds) = causa_dae::build_dae(flat_model, &dae_config(host, flat_model));
    diagnostics.extend(ds);
    let Some(dae) = dae.filter(|_| !diagnostics.iter().any(Diagnostic::is_error)) else {
        return Err(diagnostics);
    };
    causa_solve::lower(&dae, &causa_solve::Config::default())
}

/// Evaluates the model's right-hand side `der(x)` natively, through the
/// simulator's path (`causa_solve::lower` and the `causa_sim` interpreter)
/// and not through any template: the reference the generated code of
/// every target is compared with. A model with algebraic loops has no
/// explicit ODE form: its residual form `F(t, x, xdot, y_r) = 0` is solved
/// for `xdot` and `y_r` by Newton's method (from `xdot = 0` and the start
/// values of `y_r`). `Err` carries the diagnostics (a model error, or a
/// residual form without a solution at a point).
pub fn native_rhs(
    host: &mut AnalysisHost,
    flattener: &mut Flattener,
    file: Option<FileId>,
    model: &str,
    points: &[Point],
) -> Result<NativeRhs, Vec<Diagnostic>> {
    use causa_sim::exec::{Backend, Inputs, Interpreter};
    let mut m = lowered(host, flattener, file, model)?;
    let functions = causa_sim::functions::Registry::new()
        .resolve_model(&m)
        .map_err(|e| run_error(&m, e.to_string()))?;
    // The explicit right-hand side, or the residual form F(t, x, xdot, y_r)
    // of a model with algebraic loops, solved for (xdot, y_r) below.
    let (program, nr) = match (m.ode.take(), m.dae.take()) {
        (Some(ode), _) => (ode.rhs, None),
        (None, Some(dae)) => {
            let nr = dae
                .n_residual_algebraics
                .map_or(m.algebraics.len(), |k| k as usize);
            (dae.residual, Some(nr))
        }
        (None, None) => {
            return Err(run_error(
                &m,
                "the model has neither an explicit ODE nor a residual form to evaluate".to_owned(),
            ));
        }
    };
    let fail = |message: String| run_error(&m, message);
    let mut backend = Interpreter::new(std::slice::from_ref(&program), functions)
        .map_err(|e| fail(e.to_string()))?;
    let mut out = NativeRhs {
        states: m.states.iter().map(|s| s.name.clone()).collect(),
        xdot: Vec::new(),
    };
    for point in points {
        let mut x: Vec<f64> = m.states.iter().map(|v| v.start).collect();
        let mut p: Vec<f64> = m.parameters.iter().map(|v| v.start).collect();
        let mut d: Vec<f64> = m.discretes.iter().map(|v| v.start).collect();
        let y: Vec<f64> = m.algebraics.iter().map(|v| v.start).collect();
        for (name, value) in &point.values {
            let slot = [&m.states, &m.parameters, &m.discretes]
                .into_iter()
                .zip([&mut x, &mut p, &mut d])
                .find_map(|(vars, vals)| {
                    vars.iter().position(|v| &v.name == name).map(|i| (vals, i))
                });
            match slot {
                Some((vals, i)) => vals[i] = *value,
                None => return Err(fail(format!("`{name}` is not a state, input or parameter"))),
            }
        }
        let mut xdot = vec![0.0; m.states.len()];
        match nr {
            None => {
                let inputs = Inputs {
                    t: point.time,
                    x: &x,
                    y: &y,
                    p: &p,
                    d: &d,
                    ..Inputs::default()
                };
                backend.eval(0, &inputs, &mut xdot);
            }
            Some(nr) => {
                let mut w: Vec<f64> = vec![0.0; m.states.len()];
                w.extend_from_slice(&y[..nr]);
                let mut f = |w: &[f64], r: &mut [f64]| {
                    let (xd, yr) = w.split_at(m.states.len());
                    let inputs = Inputs {
                        t: point.time,
                        x: &x,
                        xdot: xd,
                        y: yr,
                        p: &p,
                        d: &d,
                        ..Inputs::default()
                    };
                    backend.eval(0, &inputs, r);
                };
                solve_residual(&mut f, &mut w).map_err(|why| {
                    fail(format!(
                        "the residual form has no solution for der(x) at t = {}: {why}",
                        point.time
                    ))
                })?;
                xdot.copy_from_slice(&w[..m.states.len()]);
            }
        }
        out.xdot.push(xdot);
    }
    Ok(out)
}

/// Solves `f(w) = 0` in place (a residual form for `w = [xdot; y_r]`):
/// Newton's method with a forward-difference Jacobian, partial pivoting and
/// halved steps, to a step of 1e-14 relative or a zero residual.
fn solve_residual(f: &mut dyn FnMut(&[f64], &mut [f64]), w: &mut [f64]) -> Result<(), String> {
    let n = w.len();
    let norm = |r: &[f64]| {
        r.iter().try_fold(0.0f64, |a, v| {
            if v.is_finite() {
                Some(a.max(v.abs()))
            } else {
                None
            }
        })
    };
    let mut r = vec![0.0; n];
    let mut rp = vec![0.0; n];
    f(w, &mut r);
    let mut rn = norm(&r).ok_or("a non-finite residual at the first guess")?;
    for _ in 0..100 {
        if rn == 0.0 {
            return Ok(());
        }
        let mut jac = vec![0.0; n * n];
        for j in 0..n {
            let wj = w[j];
            let h = 1e-7 * wj.abs().max(1e-5);
            w[j] = wj + h;
            f(w, &mut rp);
            w[j] = wj;
            for i in 0..n {
                jac[i * n + j] = (rp[i] - r[i]) / h;
            }
        }
        let step = causa_sim::lu_solve(jac, r.iter().map(|v| -v).collect(), n)
            .ok_or("a singular Jacobian")?;
        let mut lambda = 1.0;
        let mut trial = vec![0.0; n];
        loop {
            for i in 0..n {
                trial[i] = w[i] + lambda * step[i];
            }
            f(&trial, &mut rp);
            match norm(&rp) {
                Some(tn) if tn < rn => {
                    rn = tn;
                    break;
                }
                _ if lambda < 1e-4 => {
                    let tiny = step
                        .iter()
                        .zip(w.iter())
                        .all(|(s, v)| s.abs() <= 1e-9 * v.abs().max(1e-10));
                    return if tiny {
                        Ok(())
                    } else {
                        Err(format!("Newton's method stalled at a residual of {rn:e}"))
                    };
                }
                _ => lambda *= 0.5,
            }
        }
        let small = step
            .iter()
            .zip(trial.iter())
            .all(|(s, v)| (lambda * s).abs() <= 1e-14 * v.abs().max(1e-10));
        w.copy_from_slice(&trial);
        r.copy_from_slice(&rp);
        if small {
            return Ok(());
        }
    }
    Err(format!(
        "Newton's method did not converge (residual {rn:e})"
    ))
}
