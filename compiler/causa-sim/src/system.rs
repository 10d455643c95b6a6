//! A model's programs compiled for one backend, with the scratch buffers
//! and the views the integrators need: `f(t, u)`, `J(t, u)·v`, the mass
//! matrix, zero crossings, the event update and the outputs.
//!
//! The unknown vector `u` is `x` for the ODE form and `[x; y]` for the
//! residual (DAE) form. For the residual form the integrators solve
//! `M u' = f(t, u)` with `f(t, u) = -F(t, x, 0, y)` and `M = ∂F/∂xdot`
//! (constant by the Solver IR contract).

use crate::SimError;
use crate::ad::{self, Partials};
use crate::exec::{Backend, BackendKind, Inputs};
use crate::functions::{FunctionTable, Registry};
use crate::jit;
use causa_ir::solve::{Model, Program, Slot};

/// Which form of the model the integrators use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    Ode,
    Dae,
}

/// Evaluation counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub rhs_evals: u64,
    pub jvp_evals: u64,
}

/// Options for [`System::new`].
#[derive(Clone, Copy, Debug)]
pub struct SystemConfig {
    pub backend: BackendKind,
    /// Use the residual form even when the model has an ODE form.
    pub prefer_dae: bool,
    /// The run's wall-time deadline: compiling the programs stops there
    /// too (see [`crate::jit::compile`]).
    pub deadline: Option<std::time::Instant>,
}

impl Default for SystemConfig {
    fn default() -> Self {
        SystemConfig {
            backend: BackendKind::Jit,
            prefer_dae: false,
            deadline: None,
        }
    }
}

const K_MAIN: usize = 0;
const K_JVP: usize = 1;
const K_ALG: usize = 2;
const K_ZC: usize = 3;
const K_UPDATE: usize = 4;
const K_OUT: usize = 5;
const K_MASS: usize = 6;
const K_INIT: usize = 7;
const K_CHECKS: usize = 8;
const K_POLES: usize = 9;
const K_DELAYS: usize = 10;
const K_INITD: usize = 11;
const K_INITCHK: usize = 12;
const K_REFRESH: usize = 13;

pub struct System {
    backend: Box<dyn Backend>,
    /// Why the JIT was not used, when it was requested and failed.
    pub jit_fallback: Option<String>,
    /// When `--solver auto` continued with ESDIRK34 after BDF failed: the
    /// time and BDF's failure.
    pub method_switch: Option<(f64, String)>,
    pub form: Form,
    pub nx: usize,
    /// Every algebraic variable (the `y` buffer, the results).
    pub ny: usize,
    /// The algebraics among the unknowns `u` of the residual form: the
    /// first `nr` of `y` (`nr == ny` unless the form computes the others).
    pub nr: usize,
    /// The residual form computes the algebraics outside `y_r` (`K_ALG`).
    mixed: bool,
    pub nd: usize,
    pub nz: usize,
    /// The spans of the divisions whose denominators [`System::pole_denominators`] gives.
    pub pole_spans: Vec<Option<causa_base::Span>>,
    pub n_out: usize,
    /// The discrete slots `Model::discrete_refresh` computes.
    refresh_slots: Vec<u32>,
    pub p: Vec<f64>,
    pub d: Vec<f64>,
    /// Nonzeros `(row, col, value)` of the mass matrix (DAE form), after
    /// `mix`: `[I 0; 0 0]`.
    pub mass: Vec<(usize, usize, f64)>,
    /// The row transformation to the semi-explicit form (`rowmix.rs`),
    /// applied to `f` and `J v`.
    mix: Option<crate::rowmix::RowMix>,
    mix_buf: Vec<f64>,
    /// When the run's wall-time limit runs out (checked by long loops).
    pub deadline: Option<std::time::Instant>,
    /// The model time of the first evaluation after the deadline: from
    /// then on [`System::rhs`] and [`System::jvp`] return NaN at once, so
    /// the step, Newton iteration or event iteration under way ends
    /// quickly instead of running past the limit, and `simulate` reports
    /// the wall-time limit at this time.
    pub timed_out: Option<f64>,
    /// When the deadline is next looked at (in evaluations) and when it was
    /// last: [`System::past_deadline`] adapts the stride between looks.
    deadline_check: (u64, u64, Option<(std::time::Instant, u64)>),
    /// Set from outside to stop the run (checked with the deadline).
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    pub counters: Counters,
    /// The first `(t, u)` since it was last cleared at which `f` computed a
    /// non-finite value from a finite `u` (an integrator's trial point), to
    /// explain a failed step.
    pub first_nonfinite: Option<(f64, Vec<f64>)>,
    /// Likewise for the algebraics `g` of the ODE form (results, events).
    pub first_nonfinite_algebraic: Option<(f64, Vec<f64>)>,
    /// The history of the delayed expressions (`delay.rs`), when the model
    /// has any, and their number.
    delays: Option<(std::sync::Arc<crate::delay::DelayHistory>, usize)>,
    alg_program: Program,
    update_program: Program,
    zc_program: Program,
    /// The whole initialization system's program, compiled on first use
    /// (only when the initialization over the free states fails), and the
    /// backend kind and deadline to compile it with.
    whole_program: Program,
    whole_backend: Option<Box<dyn Backend>>,
    /// Why compiling `whole_program` failed.
    pub whole_compile_error: Option<String>,
    backend_kind: BackendKind,
    compile_deadline: Option<std::time::Instant>,
    /// `f`'s program and the function table, to explain non-finite values.
    main_program: Program,
    jvp_program: Program,
    trace_functions: FunctionTable,
    zeros: Vec<f64>,
    y: Vec<f64>,
    xdot: Vec<f64>,
    tmp: Vec<f64>,
    /// The `(t, u, d)` that `y` and `xdot` were last derived for: the
    /// programs evaluated after a step (zero crossings, checks, pole
    /// monitors, outputs) share one derivation.
    derived_at: Option<(f64, Vec<f64>, Vec<f64>)>,
    /// Per zero crossing, the value its relation holds between events
    /// (MLS 8.5), NaN while relations are literal (the initialization, the
    /// event iteration): see [`System::hold_relations`].
    held: Vec<f64>,
    /// Per zero crossing `z = a - b`, the comparison of its relation
    /// `a op b` (`None`: no program reads it with events).
    relation_ops: Vec<Option<causa_ir::solve::CmpOp>>,
}

/// The comparison of each zero crossing's relation, from the programs
/// that read it with events (the lowering emits `a op b` as written, with
/// the crossing `a - b`).
fn relation_ops(model: &Model) -> Vec<Option<causa_ir::solve::CmpOp>> {
    use causa_ir::solve::{Op, Relation};
    let mut ops = vec![None; model.n_zero_crossings()];
    let programs = [
        model.ode.as_ref().map(|o| &o.rhs),
        model.ode.as_ref().map(|o| &o.algebraics),
        model.dae.as_ref().map(|d| &d.residual),
        Some(&model.outputs),
        Some(&model.zero_crossings),
    ];
    for p in programs.into_iter().flatten() {
        for inst in &p.insts {
            if let Op::Compare {
                op,
                relation: Relation::Event(z),
                ..
            } = inst.op
                && let Some(slot) = ops.get_mut(z as usize)
            {
                *slot = Some(op);
            }
        }
    }
    ops
}

fn program_or_empty(p: Option<&Program>, name: &str, n_out: usize) -> Program {
    p.cloned()
        .unwrap_or_else(|| Program::new(name, n_out as u32))
}

impl System {
    pub fn new(
        model: &Model,
        registry: &Registry,
        config: SystemConfig,
    ) -> Result<System, SimError> {
        // `delay` reads the run's own history (MLS 3.7.4.1).
        let delays = model.delays.as_ref().map(|d| {
            (
                std::sync::Arc::new(crate::delay::DelayHistory::new(d.max.clone())),
                d.inputs.n_out as usize,
            )
        });
        let functions = match &delays {
            Some((history, _)) => {
                let mut registry = registry.clone();
                registry.register(history.native());
                registry.resolve_model(model)?
            }
            None => registry.resolve_model(model)?,
        };
        let (nx, ny, nd) = (model.n_states(), model.n_algebraics(), model.n_discretes());
        let form = match (&model.ode, &model.dae) {
            (Some(_), Some(_)) if config.prefer_dae => Form::Dae,
            (Some(_), _) => Form::Ode,
            (None, Some(_)) => Form::Dae,
            (None, None) => {
                return Err(
                    SimError::new("the model has neither an ODE nor a residual form")
                        .at(model.span),
                );
            }
        };
        check_len(&model.update, nx + nd)?;
        let mut partials = Partials::new(&functions);
        let (main, jvp, alg, mass) = match form {
            Form::Ode => {
                let ode = model.ode.as_ref().expect("ODE form");
                check_len(&ode.rhs, nx)?;
                check_len(&ode.algebraics, ny)?;
                let jvp = ad::jvp(&ode.rhs, &[Slot::X], &functions, &mut partials)?;
                (
                    ode.rhs.clone(),
                    jvp,
                    ode.algebraics.clone(),
                    Program::new("mass", 0),
                )
            }
            Form::Dae => {
                let dae = model.dae.as_ref().expect("DAE form");
                let nr = dae.n_residual(ny);
                check_len(&dae.residual, nx + nr)?;
                let jvp = ad::jvp(
                    &dae.residual,
                    &[Slot::X, Slot::Y],
                    &functions,
                    &mut partials,
                )?;
                let mass = ad::jvp(&dae.residual, &[Slot::Xdot], &functions, &mut partials)?;
                let alg = match &dae.solved_algebraics {
                    Some(p) => {
                        check_len(p, ny)?;
                        p.clone()
                    }
                    None => Program::new("algebraics", 0),
                };
                (dae.residual.clone(), jvp, alg, mass)
            }
        };
        // The tangent programs keep only what their outputs read (the
        // primal values a derivative needs, not every primal value).
        let effects = model.calls_with_effects();
        let keep_call = |f: u32| effects.get(f as usize).copied().unwrap_or(true);
        let (mut jvp, mut mass) = (jvp, mass);
        jvp.optimize(&keep_call);
        mass.optimize(&keep_call);
        let (poles, pole_spans) = pole_monitor(&alg);
        let functions: FunctionTable = partials.finish(&functions);
        let main_program = main.clone();
        let alg_program = alg.clone();
        let jvp_program = jvp.clone();
        let trace_functions = functions.clone();
        let programs = vec![
            main,
            jvp,
            alg,
            model.zero_crossings.clone(),
            model.update.clone(),
            program_or_empty(Some(&model.outputs), "outputs", 0),
            mass,
            program_or_empty(model.initial.as_ref().map(|i| &i.residual), "initial", 0),
            model.assertion_checks.clone(),
            poles.clone(),
            program_or_empty(model.delays.as_ref().map(|d| &d.inputs), "delays", 0),
            program_or_empty(
                model.initial_discretes.as_ref().map(|i| &i.program),
                "initial_discretes",
                0,
            ),
            program_or_empty(
                model.initial_checks.as_ref().map(|c| &c.program),
                "initial_checks",
                0,
            ),
            program_or_empty(
                model.discrete_refresh.as_ref().map(|r| &r.program),
                "discrete_refresh",
                0,
            ),
        ];
        let (backend, jit_fallback) =
            jit::compile(&programs, functions, config.backend, config.deadline)?;
        let nr = match (form, &model.dae) {
            (Form::Dae, Some(dae)) => dae.n_residual(ny),
            _ => ny,
        };
        let mixed = form == Form::Dae
            && model
                .dae
                .as_ref()
                .is_some_and(|d| d.solved_algebraics.is_some());
        let n = nx + nr;
        let mut system = System {
            backend,
            jit_fallback,
            method_switch: None,
            form,
            nx,
            ny,
            nr,
            mixed,
            nd,
            nz: model.n_zero_crossings(),
            pole_spans,
            n_out: model.outputs.n_out as usize,
            refresh_slots: model
                .discrete_refresh
                .as_ref()
                .map(|r| r.slots.clone())
                .unwrap_or_default(),
            p: model.parameters.iter().map(|v| v.start).collect(),
            d: model.discretes.iter().map(|v| v.start).collect(),
            mass: Vec::new(),
            mix: None,
            mix_buf: Vec::new(),
            deadline: None,
            timed_out: None,
            deadline_check: (0, 1, None),
            counters: Counters::default(),
            first_nonfinite: None,
            first_nonfinite_algebraic: None,
            delays,
            alg_program,
            update_program: model.update.clone(),
            zc_program: model.zero_crossings.clone(),
            whole_program: program_or_empty(
                model.initial.as_ref().and_then(|i| i.whole.as_ref()),
                "initial_whole",
                0,
            ),
            whole_backend: None,
            whole_compile_error: None,
            backend_kind: config.backend,
            compile_deadline: config.deadline,
            main_program,
            jvp_program,
            trace_functions,
            zeros: vec![0.0; n.max(1)],
            y: model.algebraics.iter().map(|v| v.start).collect(),
            xdot: vec![0.0; nx],
            tmp: vec![0.0; n.max(nx + nd).max(1)],
            derived_at: None,
            cancel: None,
            held: vec![f64::NAN; model.n_zero_crossings()],
            relation_ops: relation_ops(model),
        };
        if form == Form::Dae {
            system.assemble_mass();
            let names: Vec<String> = model.states.iter().map(|v| v.name.clone()).collect();
            system.mix = crate::rowmix::RowMix::new(n, nx, &system.mass, &names)
                .map_err(|e| e.at(model.span))?;
            if system.mix.is_some() {
                system.mass = (0..nx).map(|j| (j, j, 1.0)).collect();
            }
        }
        Ok(system)
    }

    /// An error when the wall-time limit has run out or the run was
    /// cancelled.
    pub fn check_deadline(&self, t: f64) -> Result<(), SimError> {
        if self
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
        {
            return Err(SimError::new("the run was cancelled").at_time(t));
        }
        if let Some(t) = self.timed_out {
            return Err(
                SimError::new("the wall-time limit ran out before the stop time").at_time(t),
            );
        }
        match self.deadline {
            Some(d) if std::time::Instant::now() > d => {
                Err(SimError::new("the wall-time limit ran out before the stop time").at_time(t))
            }
            _ => Ok(()),
        }
    }

    pub fn backend_name(&self) -> &'static str {
        self.backend.name()
    }

    /// Length of `u`.
    pub fn n_unknowns(&self) -> usize {
        match self.form {
            Form::Ode => self.nx,
            Form::Dae => self.nx + self.nr,
        }
    }

    /// The start values as `u`.
    pub fn start(&self, model: &Model) -> Vec<f64> {
        let mut u: Vec<f64> = model.states.iter().map(|v| v.start).collect();
        if self.form == Form::Dae {
            u.extend(model.algebraics[..self.nr].iter().map(|v| v.start));
        }
        u
    }

    fn assemble_mass(&mut self) {
        let n = self.nx + self.nr;
        let mut dxdot = vec![0.0; self.nx];
        let mut col = vec![0.0; n];
        let zeros = vec![0.0; n];
        for j in 0..self.nx {
            dxdot.iter_mut().for_each(|v| *v = 0.0);
            dxdot[j] = 1.0;
            let inputs = Inputs {
                held: &self.held,
                t: 0.0,
                x: &zeros[..self.nx],
                xdot: &zeros[..self.nx],
                y: &zeros[self.nx..],
                p: &self.p,
                d: &self.d,
                dxdot: &dxdot,
                ..Inputs::default()
            };
            self.backend.eval(K_MASS, &inputs, &mut col);
            for (i, &v) in col.iter().enumerate() {
                if v != 0.0 {
                    self.mass.push((i, j, v));
                }
            }
        }
    }

    /// Whether `M` is the identity on the state rows and zero elsewhere, so
    /// that `xdot = f(t, u)[..nx]`.
    pub fn mass_is_semi_explicit(&self) -> bool {
        self.mass.len() == self.nx && self.mass.iter().all(|&(i, j, v)| i == j && v == 1.0)
    }

    fn split<'a>(&self, u: &'a [f64]) -> (&'a [f64], &'a [f64]) {
        match self.form {
            Form::Ode => (u, &[]),
            Form::Dae => u.split_at(self.nx),
        }
    }

    /// Where `f(t, u)` first computes a non-finite value from finite
    /// operands: the operation and its source span (see
    /// [`crate::exec::trace_nonfinite`]).
    pub fn explain_nonfinite(
        &self,
        t: f64,
        u: &[f64],
    ) -> Option<(String, Option<causa_base::Span>)> {
        // Past the deadline every evaluation is NaN by design: nothing to
        // explain, and a trace through the interpreter would run on past
        // the limit (a medium model's property functions: 0.6 s).
        if self.timed_out.is_some() {
            return None;
        }
        let inputs = self.inputs_at(t, u, None);
        crate::exec::trace_nonfinite(&self.main_program, &self.trace_functions, &inputs)
    }

    /// Like [`System::explain_nonfinite`] for one pass of the event update.
    pub fn explain_nonfinite_update(
        &mut self,
        t: f64,
        u: &[f64],
    ) -> Option<(String, Option<causa_base::Span>)> {
        // Past the deadline every evaluation is NaN by design: nothing to
        // explain, and a trace through the interpreter would run on past
        // the limit (a medium model's property functions: 0.6 s).
        if self.timed_out.is_some() {
            return None;
        }
        self.fill_derived(t, u);
        let inputs = Inputs {
            held: &self.held,
            t,
            x: &u[..self.nx],
            xdot: &self.xdot,
            y: &self.y,
            p: &self.p,
            d: &self.d,
            ..Inputs::default()
        };
        crate::exec::trace_nonfinite(&self.update_program, &self.trace_functions, &inputs)
    }

    /// Like [`System::explain_nonfinite`] for the algebraics `g(t, x)` of
    /// the ODE form (the derivatives are recomputed first).
    pub fn explain_nonfinite_algebraics(
        &mut self,
        t: f64,
        u: &[f64],
    ) -> Option<(String, Option<causa_base::Span>)> {
        // Past the deadline every evaluation is NaN by design: nothing to
        // explain, and a trace through the interpreter would run on past
        // the limit (a medium model's property functions: 0.6 s).
        if self.timed_out.is_some() {
            return None;
        }
        let mut xdot = vec![0.0; self.n_unknowns()];
        self.rhs(t, u, &mut xdot);
        let inputs = Inputs {
            held: &self.held,
            t,
            x: u,
            xdot: &xdot[..self.nx],
            p: &self.p,
            d: &self.d,
            ..Inputs::default()
        };
        crate::exec::trace_nonfinite(&self.alg_program, &self.trace_functions, &inputs)
    }

    /// Like [`System::explain_nonfinite`] for the whole initialization
    /// system at `(x, xdot, y)` (`y` with λ after it).
    pub fn explain_nonfinite_whole(
        &self,
        t: f64,
        x: &[f64],
        xdot: &[f64],
        y: &[f64],
    ) -> Option<(String, Option<causa_base::Span>)> {
        if self.timed_out.is_some() || self.check_deadline(t).is_err() {
            return None;
        }
        let inputs = Inputs {
            held: &self.held,
            t,
            x,
            xdot,
            y,
            p: &self.p,
            d: &self.d,
            ..Inputs::default()
        };
        crate::exec::trace_nonfinite(&self.whole_program, &self.trace_functions, &inputs)
    }

    /// Like [`System::explain_nonfinite`] for `∂f/∂u (t, u) · v`.
    pub fn explain_nonfinite_jvp(
        &self,
        t: f64,
        u: &[f64],
        v: &[f64],
    ) -> Option<(String, Option<causa_base::Span>)> {
        // Past the deadline every evaluation is NaN by design: nothing to
        // explain, and a trace through the interpreter would run on past
        // the limit (a medium model's property functions: 0.6 s).
        if self.timed_out.is_some() {
            return None;
        }
        let inputs = self.inputs_at(t, u, Some(v));
        crate::exec::trace_nonfinite(&self.jvp_program, &self.trace_functions, &inputs)
    }

    /// The inputs of `f` (and, with a direction `v`, of `J v`) at `(t, u)`.
    fn inputs_at<'s>(&'s self, t: f64, u: &'s [f64], v: Option<&'s [f64]>) -> Inputs<'s> {
        let (x, y) = self.split(u);
        let (dx, dy) = v.map_or((&[][..], &[][..]), |v| self.split(v));
        Inputs {
            held: &self.held,
            t,
            x,
            xdot: &self.zeros[..self.nx],
            y,
            p: &self.p,
            d: &self.d,
            dx,
            dxdot: if v.is_some() {
                &self.zeros[..self.nx]
            } else {
                &[]
            },
            dy,
        }
    }

    /// `f(t, u)`.
    /// Past the wall-time deadline. The clock is looked at about once a
    /// millisecond: the stride between looks (in evaluations, 1 to 1024)
    /// doubles while looks come sooner and halves when they come later
    /// than that, so an evaluation that takes milliseconds (a medium
    /// model's property functions iterating inside) is followed by a look,
    /// and a cheap one costs a clock read per thousand.
    fn past_deadline(&mut self, t: f64) -> bool {
        if self.timed_out.is_some() {
            return true;
        }
        let Some(d) = self.deadline else {
            return false;
        };
        let n = self.counters.rhs_evals + self.counters.jvp_evals;
        let (next, stride, last) = self.deadline_check;
        if n < next {
            return false;
        }
        let now = std::time::Instant::now();
        // An evaluation that would end past the deadline is not started:
        // the time one takes is the average since the last look (under
        // load a medium model's evaluation takes tens of milliseconds).
        let (since, per_eval) = last.map_or(
            (std::time::Duration::ZERO, std::time::Duration::ZERO),
            |(l, k)| {
                let since = now - l;
                (
                    since,
                    since / u32::try_from(n - k).unwrap_or(u32::MAX).max(1),
                )
            },
        );
        // 50 ms are kept for winding down (the error, the partial result
        // and the compiled code dropped: 10 ms were not enough under load
        // 12 on 2 cores).
        if now + per_eval + std::time::Duration::from_millis(50) > d {
            self.timed_out = Some(t);
            return true;
        }
        let stride = if since < std::time::Duration::from_millis(1) {
            (stride * 2).min(1024)
        } else if since > std::time::Duration::from_millis(4) {
            (stride / 2).max(1)
        } else {
            stride
        };
        self.deadline_check = (n + stride, stride, Some((now, n)));
        false
    }

    pub fn rhs(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.counters.rhs_evals += 1;
        if self.past_deadline(t) {
            out.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        }
        let (x, y) = self.split(u);
        let inputs = Inputs {
            held: &self.held,
            t,
            x,
            xdot: &self.zeros[..self.nx],
            y,
            p: &self.p,
            d: &self.d,
            ..Inputs::default()
        };
        self.backend.eval(K_MAIN, &inputs, out);
        if self.first_nonfinite.is_none()
            && out.iter().any(|v| !v.is_finite())
            && u.iter().all(|v| v.is_finite())
        {
            self.first_nonfinite = Some((t, u.to_vec()));
        }
        if self.form == Form::Dae {
            out.iter_mut().for_each(|v| *v = -*v);
            if let Some(mix) = &self.mix {
                mix.apply(out, &mut self.mix_buf);
            }
        }
    }

    /// `∂f/∂u (t, u) · v`.
    pub fn jvp(&mut self, t: f64, u: &[f64], v: &[f64], out: &mut [f64]) {
        self.counters.jvp_evals += 1;
        if self.past_deadline(t) {
            out.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        }
        let (x, y) = self.split(u);
        let (dx, dy) = self.split(v);
        let inputs = Inputs {
            held: &self.held,
            t,
            x,
            xdot: &self.zeros[..self.nx],
            y,
            p: &self.p,
            d: &self.d,
            dx,
            dxdot: &self.zeros[..self.nx],
            dy,
        };
        self.backend.eval(K_JVP, &inputs, out);
        if self.form == Form::Dae {
            out.iter_mut().for_each(|v| *v = -*v);
            if let Some(mix) = &self.mix {
                mix.apply(out, &mut self.mix_buf);
            }
        }
    }

    /// Fill the internal `y` and `xdot` buffers for `u`.
    fn fill_derived(&mut self, t: f64, u: &[f64]) {
        if let Some((t0, u0, d0)) = &self.derived_at
            && *t0 == t
            && u0.as_slice() == u
            && *d0 == self.d
        {
            return;
        }
        self.fill_derived_now(t, u);
        match &mut self.derived_at {
            Some((t0, u0, d0)) => {
                *t0 = t;
                u0.clear();
                u0.extend_from_slice(u);
                d0.clear();
                d0.extend_from_slice(&self.d);
            }
            None => self.derived_at = Some((t, u.to_vec(), self.d.clone())),
        }
    }

    fn fill_derived_now(&mut self, t: f64, u: &[f64]) {
        let nx = self.nx;
        let mut tmp = std::mem::take(&mut self.tmp);
        self.rhs(t, u, &mut tmp[..self.n_unknowns()]);
        self.xdot.copy_from_slice(&tmp[..nx]);
        self.tmp = tmp;
        // Past the deadline nothing more is evaluated (a medium model's
        // algebraics at each of a long step's output points took 0.35 s
        // past the limit: R134a1).
        if self.timed_out.is_some() {
            self.y.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        }
        match self.form {
            Form::Ode => {
                let inputs = Inputs {
                    held: &self.held,
                    t,
                    x: u,
                    xdot: &self.xdot,
                    p: &self.p,
                    d: &self.d,
                    ..Inputs::default()
                };
                self.backend.eval(K_ALG, &inputs, &mut self.y);
                if self.first_nonfinite_algebraic.is_none()
                    && self.y.iter().any(|v| !v.is_finite())
                    && u.iter().all(|v| v.is_finite())
                {
                    self.first_nonfinite_algebraic = Some((t, u.to_vec()));
                }
            }
            Form::Dae if self.mixed => {
                let inputs = Inputs {
                    held: &self.held,
                    t,
                    x: &u[..nx],
                    xdot: &self.xdot,
                    y: &u[nx..],
                    p: &self.p,
                    d: &self.d,
                    ..Inputs::default()
                };
                self.backend.eval(K_ALG, &inputs, &mut self.y);
            }
            Form::Dae => self.y.copy_from_slice(&u[nx..]),
        }
    }

    fn eval_with_derived(&mut self, kernel: usize, t: f64, u: &[f64], out: &mut [f64]) {
        self.fill_derived(t, u);
        self.eval_held(kernel, t, u, out);
    }

    /// Evaluates program `kernel` at `(t, u)` with the derivatives and
    /// algebraics as this system holds them (not derived again).
    fn eval_held(&mut self, kernel: usize, t: f64, u: &[f64], out: &mut [f64]) {
        if self.timed_out.is_some() {
            out.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        }
        let inputs = Inputs {
            held: &self.held,
            t,
            x: &u[..self.nx],
            xdot: &self.xdot,
            y: &self.y,
            p: &self.p,
            d: &self.d,
            ..Inputs::default()
        };
        self.backend.eval(kernel, &inputs, out);
    }

    /// The algebraic variables at `(t, u)`.
    pub fn algebraics(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.fill_derived(t, u);
        out.copy_from_slice(&self.y);
    }

    /// The state derivatives at `(t, u)`.
    pub fn state_derivatives(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.fill_derived(t, u);
        out.copy_from_slice(&self.xdot);
    }

    /// The algebraic variables' program at `(t, u)` followed by the
    /// denominators of its divisions by time-varying values
    /// ([`System::pole_spans`]); `out` has `ny + pole_spans.len()` entries.
    pub fn pole_denominators(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.fill_derived(t, u);
        let nx = self.nx;
        let inputs = match self.form {
            Form::Ode => Inputs {
                held: &self.held,
                t,
                x: u,
                xdot: &self.xdot,
                p: &self.p,
                d: &self.d,
                ..Inputs::default()
            },
            Form::Dae => Inputs {
                held: &self.held,
                t,
                x: &u[..nx],
                xdot: &self.xdot,
                y: &u[nx..],
                p: &self.p,
                d: &self.d,
                ..Inputs::default()
            },
        };
        self.backend.eval(K_POLES, &inputs, out);
    }

    /// MLS 8.5: between events a relation that generates events keeps the
    /// value it has after the last event; it changes only at the event
    /// its zero crossing locates. Holds each relation at its literal value
    /// at `(t, u)` (the right limit of an event, or the end of the
    /// initialization), from the sign of its crossing `a - b` (exact:
    /// `a - b < 0` exactly when `a < b` in IEEE arithmetic). The
    /// integrator then steps across a switching point with the relation
    /// of the side it came from, and the event switches it: a Newton
    /// iteration never meets a residual that jumps inside a step.
    pub fn hold_relations(&mut self, t: f64, u: &[f64]) {
        use causa_ir::solve::CmpOp;
        self.release_relations();
        if self.nz == 0 {
            return;
        }
        let mut z = vec![0.0; self.nz];
        self.zero_crossings(t, u, &mut z);
        for (k, h) in self.held.iter_mut().enumerate() {
            let v = z[k];
            *h = match self.relation_ops.get(k).copied().flatten() {
                _ if v.is_nan() => f64::NAN,
                Some(CmpOp::Lt) => f64::from(u8::from(v < 0.0)),
                Some(CmpOp::Le) => f64::from(u8::from(v <= 0.0)),
                Some(CmpOp::Gt) => f64::from(u8::from(v > 0.0)),
                Some(CmpOp::Ge) => f64::from(u8::from(v >= 0.0)),
                _ => f64::NAN,
            };
        }
        self.derived_at = None;
    }

    /// Evaluate every relation literally (the event iteration, MLS 8.6).
    pub fn release_relations(&mut self) {
        if self.held.iter().any(|h| !h.is_nan()) {
            self.held.iter_mut().for_each(|h| *h = f64::NAN);
            self.derived_at = None;
        }
    }

    pub fn zero_crossings(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.eval_with_derived(K_ZC, t, u, out);
    }

    /// The residual form's `∂f/∂y_r` at `(t, u)`, by columns (one `J·v`
    /// each): the algebraic rows `J_yy` (`nr × nr`) and the differential
    /// rows `J_xy` (`nx × nr`: how `xdot` moves with `y_r`), row-major.
    pub fn algebraic_jacobian(&mut self, t: f64, u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let nx = self.nx;
        let total = u.len();
        let n = total - nx;
        let mut jyy = vec![0.0; n * n];
        let mut jxy = vec![0.0; nx * n];
        let mut e = vec![0.0; total];
        let mut col = vec![0.0; total];
        for k in 0..n {
            e.iter_mut().for_each(|v| *v = 0.0);
            e[nx + k] = 1.0;
            self.jvp(t, u, &e, &mut col);
            for i in 0..n {
                jyy[i * n + k] = col[nx + i];
            }
            for i in 0..nx {
                jxy[i * n + k] = col[i];
            }
        }
        (jyy, jxy)
    }

    /// A bound on the error of each zero crossing's value at `(t, u)`,
    /// with the relations as they are held: what its computed value may
    /// differ from the exact value of its expression at the states `x`
    /// by. The states are taken as exact; the derivatives and algebraics
    /// the crossing reads carry the bounds of their own computation: a
    /// running error bound of each program ([`crate::exec::rounding_bound`]),
    /// and for the residual form's algebraic unknowns, solved by Newton's
    /// method, `|J⁻¹| (|g| + e_g)` with `g` the algebraic rows' residual
    /// left at `u`, `e_g` its rounding bound and `J = ∂g/∂y` (first order:
    /// `y - y* ≈ -J⁻¹ (g(y) - g(y*))`). A crossing whose value is inside
    /// its bound has no sign the arithmetic determines (an ideal diode's
    /// `s` at 1.6e-14 where its current is a difference of 100 A ones).
    /// Diagnostics and events only: allocates; a singular `J` gives
    /// infinite bounds.
    pub fn crossing_bounds(&mut self, t: f64, u: &[f64]) -> Vec<f64> {
        use crate::exec::{InputBounds, rounding_bound, rounding_bound_with};
        if self.nz == 0 {
            return Vec::new();
        }
        self.fill_derived(t, u);
        let nx = self.nx;
        // The residual form's values and Jacobian first (they evaluate).
        let dae = if self.form == Form::Dae {
            let n = self.nr;
            let total = nx + n;
            let mut fu = vec![0.0; total];
            self.rhs(t, u, &mut fu);
            let (jac, jxy) = self.algebraic_jacobian(t, u);
            Some((fu, jac, jxy))
        } else {
            None
        };
        let f = &self.trace_functions;
        let (xdot_b, y_b) = match dae {
            None => {
                let inputs = Inputs {
                    held: &self.held,
                    t,
                    x: u,
                    p: &self.p,
                    d: &self.d,
                    ..Inputs::default()
                };
                let xdot_b = rounding_bound(&self.main_program, f, &inputs);
                let inputs = Inputs {
                    xdot: &self.xdot,
                    ..inputs
                };
                let bounds = InputBounds {
                    xdot: &xdot_b,
                    ..InputBounds::default()
                };
                let y_b = rounding_bound_with(&self.alg_program, f, &inputs, &bounds);
                (xdot_b, y_b)
            }
            Some((fu, mut jac, jxy)) => {
                let n = self.nr;
                let inputs = Inputs {
                    held: &self.held,
                    t,
                    x: &u[..nx],
                    xdot: &self.zeros[..nx],
                    y: &u[nx..],
                    p: &self.p,
                    d: &self.d,
                    ..Inputs::default()
                };
                let raw = rounding_bound(&self.main_program, f, &inputs);
                let rows = match &self.mix {
                    Some(mix) => mix.apply_bound(&raw),
                    None => raw,
                };
                let r: Vec<f64> = (0..n).map(|i| fu[nx + i].abs() + rows[nx + i]).collect();
                let yr_b: Vec<f64> = match crate::rowmix::invert(&mut jac, n) {
                    Some(inv) => (0..n)
                        .map(|i| (0..n).map(|k| inv[i * n + k].abs() * r[k]).sum())
                        .collect(),
                    None => vec![f64::INFINITY; n],
                };
                let xdot_b: Vec<f64> = (0..nx)
                    .map(|i| {
                        rows[i]
                            + (0..n)
                                .map(|k| {
                                    let a = jxy[i * n + k].abs();
                                    if a == 0.0 { 0.0 } else { a * yr_b[k] }
                                })
                                .sum::<f64>()
                    })
                    .collect();
                let y_b = if self.mixed {
                    let inputs = Inputs {
                        xdot: &self.xdot,
                        ..inputs
                    };
                    let bounds = InputBounds {
                        xdot: &xdot_b,
                        y: &yr_b,
                        ..InputBounds::default()
                    };
                    rounding_bound_with(&self.alg_program, f, &inputs, &bounds)
                } else {
                    yr_b
                };
                (xdot_b, y_b)
            }
        };
        let inputs = Inputs {
            held: &self.held,
            t,
            x: &u[..nx],
            xdot: &self.xdot,
            y: &self.y,
            p: &self.p,
            d: &self.d,
            ..Inputs::default()
        };
        let bounds = InputBounds {
            xdot: &xdot_b,
            y: &y_b,
            ..InputBounds::default()
        };
        rounding_bound_with(&self.zc_program, f, &inputs, &bounds)
    }

    /// The run-time checks at `(t, u)`: nonzero while each holds
    /// ([`causa_ir::solve::Model::assertions`]).
    pub fn assertion_checks(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.eval_with_derived(K_CHECKS, t, u, out);
    }

    /// One pass of the event update: `out = [x_new; d_new]`, reading `pre`
    /// values from `self.d`.
    pub fn update(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.eval_with_derived(K_UPDATE, t, u, out);
    }

    /// Sets the discrete values that initial equations give
    /// ([`causa_ir::solve::Model::initial_discretes`]), from the start
    /// values `u` (algebraics at their start values), before the
    /// initialization system is solved.
    pub fn set_initial_discretes(&mut self, model: &Model, t: f64, u: &[f64]) {
        let Some(init) = &model.initial_discretes else {
            return;
        };
        let mut out = vec![0.0; init.slots.len()];
        // The algebraics and derivatives as they start (not evaluated: the
        // start point need not be consistent yet).
        self.eval_held(K_INITD, t, u, &mut out);
        for (&slot, v) in init.slots.iter().zip(out) {
            if let Some(d) = self.d.get_mut(slot as usize) {
                *d = v;
            }
        }
    }

    /// Computes the discrete variables of
    /// [`causa_ir::solve::Model::discrete_refresh`] from the discrete
    /// values held, in place.
    pub fn refresh_discretes(&mut self, t: f64, u: &[f64]) {
        if self.refresh_slots.is_empty() {
            return;
        }
        let mut out = vec![0.0; self.refresh_slots.len()];
        self.eval_held(K_REFRESH, t, u, &mut out);
        for (&slot, v) in self.refresh_slots.iter().zip(out) {
            if let Some(d) = self.d.get_mut(slot as usize)
                && !v.is_nan()
            {
                *d = v;
            }
        }
    }

    pub fn outputs(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.eval_with_derived(K_OUT, t, u, out);
    }

    /// Records the delayed expressions at `(t, u)` in the history `delay`
    /// reads (an accepted point: a step, a side of an event) and returns
    /// their values (empty without `delay`).
    pub fn record_delays(&mut self, t: f64, u: &[f64]) -> Vec<f64> {
        self.record_delays_side(t, u, false)
    }

    /// [`record_delays`](Self::record_delays); `right`: the point is an
    /// event's right side, recorded as a second point at its instant
    /// ([`crate::delay::DelayHistory::record_side`]).
    pub fn record_delays_side(&mut self, t: f64, u: &[f64], right: bool) -> Vec<f64> {
        let Some((history, n)) = self.delays.clone() else {
            return Vec::new();
        };
        let mut values = vec![0.0; n];
        self.eval_with_derived(K_DELAYS, t, u, &mut values);
        history.record_side(t, &values, right);
        values
    }

    /// Whether the model has `delay` (a history to record).
    pub fn has_delays(&self) -> bool {
        self.delays.is_some()
    }

    /// The residual form `F(t, x, xdot, y)` with an explicit `xdot`.
    pub fn residual_with(&mut self, t: f64, x: &[f64], xdot: &[f64], y: &[f64], out: &mut [f64]) {
        let inputs = Inputs {
            held: &self.held,
            t,
            x,
            xdot,
            y,
            p: &self.p,
            d: &self.d,
            ..Inputs::default()
        };
        self.backend.eval(K_MAIN, &inputs, out);
    }

    /// The initialization residuals with explicit `x`, `xdot` and `y`.
    pub fn initial_residuals_with(
        &mut self,
        t: f64,
        x: &[f64],
        xdot: &[f64],
        y: &[f64],
        out: &mut [f64],
    ) {
        let inputs = Inputs {
            held: &self.held,
            t,
            x,
            xdot,
            y,
            p: &self.p,
            d: &self.d,
            ..Inputs::default()
        };
        self.backend.eval(K_INIT, &inputs, out);
    }

    /// The whole initialization system (`InitSystem::whole`) with explicit
    /// `x`, `xdot` and `y`: NaN past the run's deadline, so its Newton
    /// iteration ends there.
    pub fn initial_whole_with(
        &mut self,
        t: f64,
        x: &[f64],
        xdot: &[f64],
        y: &[f64],
        out: &mut [f64],
    ) {
        if self.check_deadline(t).is_err() {
            out.fill(f64::NAN);
            return;
        }
        if self.whole_backend.is_none() {
            match jit::compile(
                std::slice::from_ref(&self.whole_program),
                self.trace_functions.clone(),
                self.backend_kind,
                self.compile_deadline,
            ) {
                Ok((backend, _)) => self.whole_backend = Some(backend),
                Err(e) => {
                    self.whole_compile_error = Some(e.message.clone());
                    out.fill(f64::NAN);
                    return;
                }
            }
        }
        let inputs = Inputs {
            held: &self.held,
            t,
            x,
            xdot,
            y,
            p: &self.p,
            d: &self.d,
            ..Inputs::default()
        };
        if let Some(backend) = &mut self.whole_backend {
            backend.eval(0, &inputs, out);
        }
    }

    /// Both sides of each redundant initial equation at `(t, u)`
    /// ([`causa_ir::solve::Model::initial_checks`]).
    pub fn initial_checks(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.eval_with_derived(K_INITCHK, t, u, out);
    }

    /// The residuals of the initialization system at `(t, u)`.
    pub fn initial_residuals(&mut self, t: f64, u: &[f64], out: &mut [f64]) {
        self.eval_with_derived(K_INIT, t, u, out);
    }
}

/// The program of the denominators of `alg`'s divisions (and negative
/// integer powers) by values that vary during the run, with their spans: a
/// sign change between two accepted steps is a pole the integrator does
/// not see (an algebraic variable is not integrated).
fn pole_monitor(alg: &Program) -> (Program, Vec<Option<causa_base::Span>>) {
    use causa_ir::solve::{BinaryOp, Op, Reg};
    const MAX_MONITORS: usize = 4096;
    let mut varying = vec![false; alg.insts.len()];
    let mut insts = Vec::with_capacity(alg.insts.len());
    let mut denominators = Vec::new();
    for (i, inst) in alg.insts.iter().enumerate() {
        let v = |r: &Reg| varying[r.0 as usize];
        let this = match &inst.op {
            Op::Const(_) | Op::Store { .. } => false,
            Op::Load { slot, .. } => !matches!(slot, Slot::P),
            Op::Unary(_, a) | Op::PowI(a, _) => v(a),
            Op::Binary(_, a, b) | Op::Compare { a, b, .. } => v(a) || v(b),
            Op::Select { cond, a, b } => v(cond) || v(a) || v(b),
            Op::Call { args, .. } => args.iter().any(v),
        };
        match &inst.op {
            Op::Binary(BinaryOp::Div, _, b) | Op::PowI(b, ..)
                if varying[b.0 as usize]
                    && denominators.len() < MAX_MONITORS
                    && !matches!(inst.op, Op::PowI(_, n) if n >= 0) =>
            {
                denominators.push((*b, inst.span));
                insts.push(inst.clone());
            }
            _ => insts.push(inst.clone()),
        }
        varying[i] = this;
    }
    // Outputs: the algebraics as in `alg`, then the denominators.
    let n_alg = alg.n_out;
    let mut p = Program::new("poles", n_alg + denominators.len() as u32);
    p.insts = insts;
    let mut spans = Vec::with_capacity(denominators.len());
    for (k, (r, span)) in denominators.into_iter().enumerate() {
        p.insts.push(causa_ir::solve::Inst {
            op: Op::Store {
                index: n_alg + k as u32,
                src: r,
            },
            span,
        });
        spans.push(span);
    }
    (p, spans)
}

fn check_len(program: &Program, n: usize) -> Result<(), SimError> {
    if program.n_out as usize == n {
        Ok(())
    } else {
        Err(SimError::new(format!(
            "program `{}` has {} outputs, the model needs {n}",
            program.name, program.n_out
        )))
    }
}
