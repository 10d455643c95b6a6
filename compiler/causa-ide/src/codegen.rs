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
    /// Per point and state, the absolute uncertainty of `der(x)`: from a
    /// residual form's solution, what the rounding of the residual and the
    /// Newton step left ([`solve_residual`]); for an explicit ODE, twice
    /// the running error bound of its evaluation
    /// ([`causa_sim::exec::rounding_bound`]): another evaluation of the
    /// same expressions in another order (generated code) rounds as much,
    /// so the two differ by up to both bounds (a der(x) that cancels to
    /// zero at a steady state is rounding of the size of its terms).
    pub uncertainty: Vec<Vec<f64>>,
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
    let mut backend = Interpreter::new(std::slice::from_ref(&program), functions.clone())
        .map_err(|e| fail(e.to_string()))?;
    let mut out = NativeRhs {
        states: m.states.iter().map(|s| s.name.clone()).collect(),
        xdot: Vec::new(),
        uncertainty: Vec::new(),
    };
    for point in points {
        let mut x: Vec<f64> = m.states.iter().map(|v| v.start).collect();
        let mut p: Vec<f64> = m.parameters.iter().map(|v| v.start).collect();
        let mut d: Vec<f64> = m.discretes.iter().map(|v| v.start).collect();
        let mut y: Vec<f64> = m.algebraics.iter().map(|v| v.start).collect();
        let mut given_state = vec![false; m.states.len()];
        // Unknowns of the residual form `y_r` the point gives a value for:
        // variables of the source's `der(..)` that index reduction did not
        // select as states (MLS 3.7.4 leaves the selection to the tool;
        // `y = x^2` with `der(x)` can make `y` the state and `x` an
        // algebraic solved from it).
        let mut given_algebraic: Vec<usize> = Vec::new();
        for (name, value) in &point.values {
            let slot = [&m.states, &m.parameters, &m.discretes]
                .into_iter()
                .zip([&mut x, &mut p, &mut d])
                .enumerate()
                .find_map(|(kind, (vars, vals))| {
                    vars.iter()
                        .position(|v| &v.name == name)
                        .map(|i| (kind, vals, i))
                });
            match slot {
                Some((kind, vals, i)) => {
                    vals[i] = *value;
                    if kind == 0 {
                        given_state[i] = true;
                    }
                }
                None => match m.algebraics.iter().position(|v| &v.name == name) {
                    Some(i) if nr.is_some_and(|nr| i < nr) => {
                        y[i] = *value;
                        given_algebraic.push(i);
                    }
                    _ => return Err(fail(not_a_state(&m, name, nr.is_some()))),
                },
            }
        }
        // A given unknown of `y_r` frees a state the point does not give:
        // the residual form is solved for that state instead (the same
        // number of unknowns), so the point fixes the state through the
        // equations that relate them. Which free state takes which slot
        // does not matter: the unknowns are the same set.
        let free_states: Vec<usize> = (0..m.states.len()).filter(|&i| !given_state[i]).collect();
        if !given_algebraic.is_empty() && free_states.len() != given_algebraic.len() {
            let names: Vec<String> = given_algebraic
                .iter()
                .map(|&i| format!("`{}`", m.algebraics[i].name))
                .collect();
            return Err(fail(format!(
                "the point gives {} (algebraic after index reduction, which selected the states {}) and leaves {} of the states free; a point gives as many such variables as states it leaves free",
                names.join(", "),
                state_list(&m),
                free_states.len()
            )));
        }
        let swapped: Vec<(usize, usize)> = given_algebraic
            .iter()
            .copied()
            .zip(free_states.iter().copied())
            .collect();
        let mut xdot = vec![0.0; m.states.len()];
        let mut uncertainty = vec![0.0; m.states.len()];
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
                let bound = causa_sim::exec::rounding_bound(&program, &functions, &inputs);
                for (u, b) in uncertainty.iter_mut().zip(bound) {
                    *u = 2.0 * b;
                }
            }
            Some(nr) => {
                let ns = m.states.len();
                let mut w: Vec<f64> = vec![0.0; ns];
                w.extend_from_slice(&y[..nr]);
                let mut nominal: Vec<f64> = m
                    .states
                    .iter()
                    .chain(&m.algebraics[..nr])
                    .map(|v| v.nominal)
                    .collect();
                let mut names: Vec<String> = m
                    .states
                    .iter()
                    .map(|v| format!("der({})", v.name))
                    .chain(m.algebraics[..nr].iter().map(|v| v.name.clone()))
                    .collect();
                // The slot of a given algebraic holds its free state.
                for &(a, s) in &swapped {
                    w[ns + a] = x[s];
                    nominal[ns + a] = m.states[s].nominal;
                    names[ns + a].clone_from(&m.states[s].name);
                }
                let given = y;
                let mut xs = x.clone();
                let mut yr = given[..nr].to_vec();
                let mut f = |w: &[f64], r: &mut [f64]| {
                    let (xd, wy) = w.split_at(ns);
                    yr.copy_from_slice(wy);
                    for &(a, s) in &swapped {
                        xs[s] = wy[a];
                        yr[a] = given[a];
                    }
                    let inputs = Inputs {
                        t: point.time,
                        x: &xs,
                        xdot: xd,
                        y: &yr,
                        p: &p,
                        d: &d,
                        ..Inputs::default()
                    };
                    backend.eval(0, &inputs, r);
                };
                let u = solve_residual(&mut f, &mut w, &nominal, &names).map_err(|why| {
                    fail(format!(
                        "the residual form has no solution for der(x) at t = {}: {why}",
                        point.time
                    ))
                })?;
                xdot.copy_from_slice(&w[..m.states.len()]);
                uncertainty.copy_from_slice(&u[..m.states.len()]);
            }
        }
        out.xdot.push(xdot);
        out.uncertainty.push(uncertainty);
    }
    Ok(out)
}

/// The error of a point's name that is no state, parameter or discrete
/// (nor, in a residual form, an unknown of `y_r`): the states index
/// reduction selected, when the name is one of the model's algebraics.
fn not_a_state(m: &causa_ir::solve::Model, name: &str, residual: bool) -> String {
    if m.algebraics.iter().any(|v| v.name == name) {
        let form = if residual {
            "computed from the residual form's solution"
        } else {
            "computed by the explicit right-hand side"
        };
        format!(
            "`{name}` is an algebraic variable {form} (index reduction selected the states {}): a point gives states, inputs and parameters",
            state_list(m)
        )
    } else {
        format!("`{name}` is not a state, input or parameter")
    }
}

/// The model's state names, quoted, for a diagnostic.
fn state_list(m: &causa_ir::solve::Model) -> String {
    let names: Vec<String> = m.states.iter().map(|v| format!("`{}`", v.name)).collect();
    if names.is_empty() {
        "none".to_owned()
    } else {
        names.join(", ")
    }
}

/// Solves `f(w) = 0` in place (a residual form for `w = [xdot; y_r]`):
/// Newton's method with a central-difference Jacobian, partial pivoting and
/// halved steps. `nominal[j]` is the nominal of unknown `j` (MLS 4.9: the
/// state's for a derivative, the algebraic's for `y_r`); the scale of an
/// unknown is the larger of its magnitude and its nominal, so a component
/// near zero is measured against the size it has in the model, not
/// against itself.
///
/// Converged when the full Newton step, the estimate of the remaining
/// error, is at most [`NEWTON_STEP_TOL`] of every unknown's scale, or
/// when the step cannot decrease the residual because every component of
/// it is at the rounding level of its own terms ([`at_rounding_level`]).
/// Returns each unknown's absolute uncertainty ([`uncertainty`]).
fn solve_residual(
    f: &mut dyn FnMut(&[f64], &mut [f64]),
    w: &mut [f64],
    nominal: &[f64],
    names: &[String],
) -> Result<Vec<f64>, String> {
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
    let scale = |w: &[f64], j: usize| w[j].abs().max(nominal[j].abs());
    let mut r = vec![0.0; n];
    let mut rp = vec![0.0; n];
    let mut rm = vec![0.0; n];
    f(w, &mut r);
    let mut rn = norm(&r).ok_or("a non-finite residual at the first guess")?;
    for _ in 0..100 {
        if rn == 0.0 {
            return Ok(uncertainty(f, w, &r, nominal));
        }
        let mut jac = vec![0.0; n * n];
        // The Jacobian by central differences, whose error is of the second
        // order in the increment: forward differences err by half the
        // curvature times the increment, which dominates a slope that
        // vanishes at the root (a multiple root, `y = x^2` at `y = 0`), so
        // Newton's steps there shrink by `x^2 / h` instead of halving and
        // never reach the step test. The increments: the cube root of the
        // machine epsilon of each unknown's scale (truncation and rounding
        // errors balanced for central differences), made exactly
        // representable on both sides.
        let hc: Vec<f64> = (0..n)
            .map(|j| (w[j] + f64::EPSILON.cbrt() * scale(w, j)) - w[j])
            .collect();
        for j in 0..n {
            let wj = w[j];
            w[j] = wj + hc[j];
            f(w, &mut rp);
            w[j] = wj - hc[j];
            f(w, &mut rm);
            w[j] = wj;
            for i in 0..n {
                jac[i * n + j] = (rp[i] - rm[i]) / (2.0 * hc[j]);
            }
        }
        // The increments of the rounding-level probes: the square root of
        // the machine epsilon of each unknown's scale (a curvature's
        // departure from the linearization at them stays far below the
        // rounding level being measured).
        let h: Vec<f64> = (0..n)
            .map(|j| (w[j] + f64::EPSILON.sqrt() * scale(w, j)) - w[j])
            .collect();
        let Some(step) = causa_sim::lu_solve(jac.clone(), r.iter().map(|v| -v).collect(), n) else {
            return Err(singular(&jac, names));
        };
        let weighted = (0..n).fold(0.0f64, |a, j| a.max(step[j].abs() / scale(w, j)));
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
                    return if weighted <= NEWTON_STEP_TOL || at_rounding_level(f, w, &r, &jac, &h) {
                        Ok(uncertainty(f, w, &r, nominal))
                    } else {
                        Err(format!(
                            "Newton's method stalled at a residual of {rn:e} (a step of {weighted:e} of the unknowns' scale)"
                        ))
                    };
                }
                _ => lambda *= 0.5,
            }
        }
        w.copy_from_slice(&trial);
        r.copy_from_slice(&rp);
        if lambda == 1.0 && weighted <= NEWTON_STEP_TOL {
            return Ok(uncertainty(f, w, &r, nominal));
        }
    }
    Err(format!(
        "Newton's method did not converge (residual {rn:e})"
    ))
}

/// The error of a singular Jacobian: the unknowns no residual depends on
/// at the point (a zero column) and the number of residuals that depend
/// on no unknown (zero rows), else the rank deficiency is not local to a
/// column or row.
fn singular(jac: &[f64], names: &[String]) -> String {
    let n = names.len();
    let free: Vec<&str> = (0..n)
        .filter(|&j| (0..n).all(|i| jac[i * n + j] == 0.0))
        .map(|j| names[j].as_str())
        .collect();
    let rows = (0..n)
        .filter(|&i| jac[i * n..(i + 1) * n].iter().all(|a| *a == 0.0))
        .count();
    let mut why = "a singular Jacobian".to_owned();
    if !free.is_empty() {
        let shown: Vec<String> = free.iter().take(8).map(|v| format!("`{v}`")).collect();
        let more = if free.len() > 8 {
            format!(" and {} more", free.len() - 8)
        } else {
            String::new()
        };
        why += &format!(" (no residual depends on {}{more} here)", shown.join(", "));
    }
    if rows > 0 {
        let (noun, verb) = if rows == 1 {
            ("residual", "depends")
        } else {
            ("residuals", "depend")
        };
        why += &format!(" ({rows} {noun} {verb} on no unknown here)");
    }
    why
}

/// The largest Newton step, relative to each unknown's scale, at which
/// [`solve_residual`] stops: the reference is compared with generated code
/// at a relative 1e-9, and the error left after a full step is far below
/// the step itself (quadratic convergence).
const NEWTON_STEP_TOL: f64 = 1e-12;

/// Whether every component of the residual `r` at `w` is at the rounding
/// level of its own terms, so no step can decrease it. Two estimates of
/// that level, per component `i`, the larger taken:
/// - the terms that vary with the unknowns, `jac[i][j] * w[j]` by the
///   linearization, and `r[i]` itself: a sum of `k` rounded terms carries
///   up to `k` machine epsilons of the sum of their magnitudes;
/// - the noise seen by evaluating: how far `r(w +- d e_j)` departs from
///   its linearization `r(w) +- jac[i][j] d`, at `d = h[j] / 3` and
///   `d = h[j] / 30` of the Jacobian's increments `h[j]` (not a power of
///   two of them, whose points could all sit on the doubles' spacing of a
///   larger term and hide its rounding). That departure is the curvature
///   times `d^2` plus the rounding of every term that the unknowns move,
///   including the constant terms the linearization does not see
///   (`(v + 1e6) - 1e6` rounds to the spacing of the doubles near 1e6).
///   The smaller of the two sizes' departures: rounding noise does not
///   shrink with the increment, a curvature or a kink (a residual that is
///   not smooth, `abs`) does, and is no rounding level.
fn at_rounding_level(
    f: &mut dyn FnMut(&[f64], &mut [f64]),
    w: &[f64],
    r: &[f64],
    jac: &[f64],
    h: &[f64],
) -> bool {
    rounding_level(f, w, r, jac, h)
        .is_some_and(|level| r.iter().zip(&level).all(|(v, e)| v.abs() <= *e))
}

/// Per component, the rounding level of the residual `r` at `w` (see
/// [`at_rounding_level`]); `None` if a probe is not finite.
fn rounding_level(
    f: &mut dyn FnMut(&[f64], &mut [f64]),
    w: &[f64],
    r: &[f64],
    jac: &[f64],
    h: &[f64],
) -> Option<Vec<f64>> {
    let n = w.len();
    let mut level: Vec<f64> = (0..n)
        .map(|i| {
            let row = &jac[i * n..(i + 1) * n];
            let (terms, count) = row
                .iter()
                .zip(w)
                .filter(|(a, _)| **a != 0.0)
                .fold((r[i].abs(), 1.0), |(s, k), (a, v)| {
                    (s + (a * v).abs(), k + 1.0)
                });
            count * f64::EPSILON * terms
        })
        .collect();
    let mut probe = w.to_vec();
    let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
    let mut noise = [vec![0.0f64; n], vec![0.0f64; n]];
    for (size, seen) in [1.0 / 3.0, 1.0 / 30.0].into_iter().zip(&mut noise) {
        for j in 0..n {
            let up = (w[j] + size * h[j]) - w[j];
            let down = (w[j] - size * h[j]) - w[j];
            probe[j] = w[j] + up;
            f(&probe, &mut plus);
            probe[j] = w[j] + down;
            f(&probe, &mut minus);
            probe[j] = w[j];
            for i in 0..n {
                let a = jac[i * n + j];
                let e = (plus[i] - r[i] - a * up)
                    .abs()
                    .max((minus[i] - r[i] - a * down).abs());
                if !e.is_finite() {
                    return None;
                }
                seen[i] = seen[i].max(e);
            }
        }
    }
    for i in 0..n {
        level[i] = level[i].max(noise[0][i].min(noise[1][i]));
    }
    Some(level)
}

/// The absolute uncertainty of each unknown at the solution `w` of
/// [`solve_residual`] (residual `r`): the Newton correction still due,
/// `|J^-1 r|`, plus what the residual's rounding level `e` moves the
/// solution by, `|J^-1| e`, estimated as the largest `|J^-1 (e * s)|` over
/// a few sign vectors `s` (all ones and three fixed patterns: the exact
/// `|J^-1| e` would take a solve per unknown). The Jacobian is taken again
/// at `w`. Infinite where it is singular there or a probe is not finite:
/// nothing is known of the solution's rounding then.
fn uncertainty(
    f: &mut dyn FnMut(&[f64], &mut [f64]),
    w: &[f64],
    r: &[f64],
    nominal: &[f64],
) -> Vec<f64> {
    let n = w.len();
    let mut w = w.to_vec();
    let h: Vec<f64> = (0..n)
        .map(|j| (w[j] + f64::EPSILON.sqrt() * w[j].abs().max(nominal[j].abs())) - w[j])
        .collect();
    let mut jac = vec![0.0; n * n];
    let mut rp = vec![0.0; n];
    for j in 0..n {
        let wj = w[j];
        w[j] = wj + h[j];
        f(&w, &mut rp);
        w[j] = wj;
        for i in 0..n {
            jac[i * n + j] = (rp[i] - r[i]) / h[j];
        }
    }
    let unknown = vec![f64::INFINITY; n];
    let Some(level) = rounding_level(f, &w, r, &jac, &h) else {
        return unknown;
    };
    let Some(correction) = causa_sim::lu_solve(jac.clone(), r.to_vec(), n) else {
        return unknown;
    };
    let mut u: Vec<f64> = correction.iter().map(|v| v.abs()).collect();
    let mut spread = vec![0.0f64; n];
    // Sign patterns: +, then alternating, in pairs, and in fours.
    for pattern in 0..4u32 {
        let b: Vec<f64> = (0..n)
            .map(|i| {
                let negative = pattern > 0 && (i >> (pattern - 1)) & 1 == 1;
                if negative { -level[i] } else { level[i] }
            })
            .collect();
        let Some(z) = causa_sim::lu_solve(jac.clone(), b, n) else {
            return unknown;
        };
        for (s, v) in spread.iter_mut().zip(&z) {
            *s = s.max(v.abs());
        }
    }
    for (a, s) in u.iter_mut().zip(&spread) {
        *a += s;
    }
    u
}

#[cfg(test)]
mod tests {
    use super::solve_residual;

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|j| format!("w{j}")).collect()
    }

    #[test]
    fn a_solution_component_at_zero_is_measured_against_its_nominal() -> Result<(), String> {
        // w1 = 1e-3 * w0 - 1e-4 is zero at the solution w0 = 0.1, which
        // the first row only knows to the spacing of the doubles near 1e6
        // (its residual is rounding noise there): the step of w1 is noise
        // around zero, small against the nominal 1 and not against |w1|.
        let mut f = |w: &[f64], r: &mut [f64]| {
            r[0] = ((w[0] + 1e6) - 1e6) - 0.1;
            r[1] = w[1] - 1e-3 * w[0] + 1e-4;
        };
        let mut w = [1.0, 1.0];
        let u = solve_residual(&mut f, &mut w, &[1.0, 1.0], &names(2))?;
        assert!((w[0] - 0.1).abs() <= 2.0 * 1.2e-10, "{w:?}");
        assert!(w[1].abs() <= 1e-12, "{w:?}");
        // The uncertainty covers the error the rounding near 1e6 leaves
        // (w1 = 1e-3 w0 - 1e-4 carries a thousandth of it), and is of the
        // order of that rounding, the spacing 1.2e-10.
        assert!(u[0] >= (w[0] - 0.1).abs() && u[0] <= 1e-9, "{u:?} at {w:?}");
        assert!(
            u[1] >= (w[1] - (1e-3 * w[0] - 1e-4)).abs() && u[1] <= 1e-12,
            "{u:?}"
        );
        Ok(())
    }

    #[test]
    fn a_nonlinear_residual_converges_to_a_step_of_its_scale() -> Result<(), String> {
        // der(x) = -x * y at x = 3, and y^2 = 4 (y from its start value 1).
        let mut f = |w: &[f64], r: &mut [f64]| {
            r[0] = w[0] + 3.0 * w[1];
            r[1] = w[1] * w[1] - 4.0;
        };
        let mut w = [0.0, 1.0];
        let u = solve_residual(&mut f, &mut w, &[1.0, 1.0], &names(2))?;
        // Smooth terms of magnitude ~10: an uncertainty of tens of
        // epsilons of them (k eps of the terms of each row).
        assert!(u.iter().all(|v| *v <= 100.0 * f64::EPSILON * 6.0), "{u:?}");
        assert!(
            (w[1] - 2.0).abs() <= 1e-14 && (w[0] + 6.0).abs() <= 1e-13,
            "{w:?}"
        );
        Ok(())
    }

    #[test]
    fn a_double_root_converges() -> Result<(), String> {
        // The residual form of DerExpression at the state y = 0: y = x^2
        // solved for x (a double root at 0, from the start value 1) and
        // der(y) = 2 x der(x) with der(x) = -x. A forward-difference slope
        // 2 x + h kept the steps at x^2 / h: 100 iterations ended at
        // x = 3e-10 (a residual of 9e-20) short of the step test.
        let mut f = |w: &[f64], r: &mut [f64]| {
            r[0] = 0.0 - w[1] * w[1];
            r[1] = w[0] - 2.0 * w[1] * -w[1];
        };
        let mut w = [0.0, 1.0];
        solve_residual(&mut f, &mut w, &[1.0, 1.0], &names(2))?;
        assert!(w[1].abs() <= 1e-11, "{w:?}");
        assert!(w[0].abs() <= 1e-21, "{w:?}");
        Ok(())
    }

    #[test]
    fn a_tiny_nominal_scales_the_increment_of_the_jacobian() -> Result<(), String> {
        // A current of nominal 1e-9 (amperes through a high resistance):
        // the solution is 2e-9, and an increment of the Jacobian at the
        // scale of 1 would be 5e8 times the unknown.
        let mut f = |w: &[f64], r: &mut [f64]| r[0] = 1e9 * w[0] * (1.0 + 1e8 * w[0]) - 2.0 * 1.2;
        let mut w = [0.0];
        solve_residual(&mut f, &mut w, &[1e-9], &names(1))?;
        let exact = (-1.0 + (1.0f64 + 4.0 * 1e8 * 2.4e-9).sqrt()) / (2.0 * 1e8);
        assert!((w[0] - exact).abs() <= 1e-12 * exact, "{w:?} vs {exact}");
        Ok(())
    }

    #[test]
    fn a_residual_without_a_root_is_no_solution() {
        // w^2 + 1 has no real root: its minimum 1 is no rounding level.
        let mut f = |w: &[f64], r: &mut [f64]| r[0] = w[0] * w[0] + 1.0;
        let mut w = [0.5];
        let result = solve_residual(&mut f, &mut w, &[1.0], &names(1));
        assert!(
            result
                .as_ref()
                .is_err_and(|why| why.contains("Newton") || why.contains("singular")),
            "{result:?} at {w:?}"
        );
    }

    #[test]
    fn a_singular_jacobian_names_the_unknown_nothing_depends_on() {
        // w1 = 0 is a solution, but w1 * w1 has no slope there: the
        // residual of a turbulent pressure drop at zero flow.
        let mut f = |w: &[f64], r: &mut [f64]| {
            r[0] = w[0] - 1.0;
            r[1] = 0.0 * w[1];
        };
        let mut w = [0.0, 0.0];
        let result = solve_residual(&mut f, &mut w, &[1.0, 1.0], &names(2));
        assert_eq!(
            result,
            Err("a singular Jacobian (no residual depends on `w1` here) (1 residual depends on no unknown here)".to_owned())
        );
    }

    #[test]
    fn a_kink_is_no_rounding_level() {
        // |w| + 1e-6 has no root; Newton stalls at its kink w = 0, where
        // the second difference is large but shrinks with the increment.
        let mut f = |w: &[f64], r: &mut [f64]| r[0] = w[0].abs() + 1e-6;
        let mut w = [1.0];
        assert!(
            solve_residual(&mut f, &mut w, &[1.0], &names(1)).is_err(),
            "{w:?}"
        );
    }
}
