//! The hybrid simulation driver (MLS 8.5 events, 8.6 event iteration).
//!
//! Between events an integrator ([`Stepper`]) advances `u`. After each step
//! the zero crossings are evaluated; a sign change is located by the
//! Illinois method on the step's dense output, and the earliest root is the
//! event time. Time events (`sample`) limit the step so they are hit
//! exactly. At an event the left limit is recorded, the update program is
//! iterated to a fixed point (`pre` values in `d`), the right limit is
//! recorded, and the integrator restarts from the new state.
//!
//! A zero crossing that is exactly zero right after an event counts as the
//! side its relation's value has at zero (`w > 0` at `w = 0`: negative), so
//! leaving zero to the other side is an event; one whose relation is not
//! known is masked until it leaves zero. Otherwise every sign change is an event, also one
//! right after the previous event (a ball that bounced at `h ≈ -1e-13`
//! crosses `h = 0` upwards at once): that event resets the relation
//! `h < 0`, which the next bounce's edge needs (MLS 8.5).

use crate::exec::BackendKind;
use crate::functions::Registry;
use crate::implicit;
use crate::result::SimResult;
use crate::rk45::Rk45;
use crate::system::{Form, System, SystemConfig};
use crate::{NoteKind, SimError, SimNote};
use causa_ir::solve::{AssertionKind, Model};
use std::cell::RefCell;
use std::rc::Rc;
use std::time::Instant;

/// An integrator as the driver sees it.
pub trait Stepper {
    fn t(&self) -> f64;
    fn u(&self) -> Vec<f64>;
    /// One internal step, ending at `t_stop` at the latest (exactly on it
    /// when reached).
    fn step(&mut self, t_stop: f64) -> Result<(), SimError>;
    /// The dense output at `t` within the last step.
    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), SimError>;
    /// Continue from `(t, u)` after an event; `t` lies within the last step.
    fn restart(&mut self, t: f64, u: &[f64]) -> Result<(), SimError>;
    fn steps(&self) -> u64;
}

/// Integration method (`--solver`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// BDF: robust for stiff and non-stiff models and the residual form.
    #[default]
    Auto,
    Rk45,
    Bdf,
    Esdirk34,
    TrBdf2,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto | Method::Bdf => "bdf",
            Method::Rk45 => "rk45",
            Method::Esdirk34 => "esdirk34",
            Method::TrBdf2 => "tr_bdf2",
        }
    }
}

/// Options of one run.
#[derive(Clone, Debug)]
pub struct SimConfig {
    pub start: f64,
    pub stop: f64,
    /// Output grid spacing; `None`: every accepted step.
    pub interval: Option<f64>,
    pub tolerance: f64,
    pub method: Method,
    pub backend: BackendKind,
    /// Use the residual form even if the model has an ODE form.
    pub prefer_dae: bool,
    pub max_event_iterations: usize,
    /// Stop with an error after this many events (event storms, Zeno).
    pub max_events: u64,
    /// Stop with an error when the run has taken this long (wall clock).
    pub wall_limit: Option<std::time::Duration>,
    /// Stop with an error once this is set (checked where the wall-time
    /// limit is): an editor cancelling a run.
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            start: 0.0,
            stop: 1.0,
            interval: Some(0.002),
            tolerance: 1e-6,
            method: Method::Auto,
            backend: BackendKind::Jit,
            prefer_dae: false,
            max_event_iterations: 100,
            max_events: 100_000,
            wall_limit: None,
            cancel: None,
        }
    }
}

/// What the run did (the `solver` part of the report).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimStats {
    pub method: &'static str,
    pub backend: &'static str,
    pub jit_fallback: Option<String>,
    /// `--solver auto` continued with ESDIRK34 after BDF failed: the time
    /// and BDF's failure (`method` then reads `bdf+esdirk34`).
    pub method_switch: Option<(f64, String)>,
    pub steps: u64,
    pub rhs_evals: u64,
    pub jvp_evals: u64,
    pub events: u64,
    /// Times of the events, in order (state and time events).
    pub event_times: Vec<f64>,
    /// Assertion warnings and the `terminate` that ended the run.
    pub notes: Vec<SimNote>,
}

/// Simulate `model` and return the result on the output grid plus both
/// sides of every event.
pub fn simulate(
    model: &Model,
    registry: &Registry,
    config: &SimConfig,
) -> Result<(SimResult, SimStats), SimError> {
    // The wall-time limit covers compiling the programs, the
    // initialization and the integration.
    let deadline = config.wall_limit.map(|d| Instant::now() + d);
    let system = System::new(
        model,
        registry,
        SystemConfig {
            backend: config.backend,
            prefer_dae: config.prefer_dae,
            deadline,
        },
    )
    .map_err(|e| match e.time {
        None if deadline.is_some_and(|d| Instant::now() >= d) => e.at_time(config.start),
        _ => e,
    })?;
    let stateless = system.nx == 0;
    if config.method == Method::Rk45 && system.form == Form::Dae && !stateless {
        return Err(SimError::new(
            "rk45 needs the ODE form; this model has only a residual form",
        ));
    }
    // A parameter that is not a number poisons every value computed from
    // it; the non-finite trace starts at finite inputs, so name it here.
    if let Some(p) = model.parameters.iter().find(|p| p.start.is_nan()) {
        return Err(
            SimError::new(format!("the parameter `{}` is not a number", p.name))
                .at(p.span)
                .at_time(config.start),
        );
    }
    let mut system = system;
    system.deadline = deadline;
    system.cancel = config.cancel.clone();
    let sys = Rc::new(RefCell::new(system));
    run_system(model, config, &sys, stateless).map_err(|e| {
        // Whatever failed after the deadline (a step, a Newton iteration,
        // an event iteration fed NaN), the run ran out of wall time.
        match sys.borrow().timed_out {
            Some(t) if !e.message.starts_with("the wall-time limit") => {
                SimError::new("the wall-time limit ran out before the stop time").at_time(t)
            }
            _ => e,
        }
    })
}

fn run_system(
    model: &Model,
    config: &SimConfig,
    sys: &Rc<RefCell<System>>,
    stateless: bool,
) -> Result<(SimResult, SimStats), SimError> {
    let mut driver = Driver::new(model, sys.clone(), config);
    let mut u = sys.borrow().start(model);
    sys.borrow_mut()
        .set_initial_discretes(model, config.start, &u);
    crate::init::solve(model, &mut sys.borrow_mut(), config.start, &mut u)?;
    if sys.borrow().form == Form::Dae && !stateless {
        // The algebraic unknowns consistent with the initial states before
        // the first point is recorded (the integrators start from there).
        let nx = sys.borrow().nx;
        crate::algebraic::newton_from(&mut sys.borrow_mut(), config.start, &mut u, nx)
            .map_err(|e| e.at_time(config.start))?;
    }
    driver.initial_event(config.start, &mut u)?;
    crate::init::check_redundant(model, &mut sys.borrow_mut(), config.start, &u)?;
    let rtol = config.tolerance;
    let atol = driver.atol.clone();
    let steps = match config.method {
        // Nothing to integrate: solve the algebraic equations at each step.
        _ if stateless => {
            let h = config
                .interval
                .unwrap_or((config.stop - config.start) / 500.0)
                .min((config.stop - config.start).max(1e-12));
            let mut st = crate::algebraic::AlgebraicStepper::new(sys.clone(), config.start, &u, h);
            driver.run(&mut st)?;
            st.steps()
        }
        Method::Rk45 => {
            let mut rk = Rk45::new(sys.clone(), rtol, atol, config.start, &u);
            driver.run(&mut rk)?;
            rk.steps
        }
        method => implicit::run(sys, &mut driver, method, rtol, &atol, config.start, &u)
            .map_err(|e| implicit_context(model, &sys.borrow(), e).at_time(config.start))?,
    };
    let s = sys.borrow();
    let stats = SimStats {
        method: if s.method_switch.is_some() {
            "bdf+esdirk34"
        } else {
            config.method.name()
        },
        backend: s.backend_name(),
        jit_fallback: s.jit_fallback.clone(),
        method_switch: s.method_switch.clone(),
        steps,
        rhs_evals: s.counters.rhs_evals,
        jvp_evals: s.counters.jvp_evals,
        events: driver.event_times.len() as u64,
        event_times: std::mem::take(&mut driver.event_times),
        notes: std::mem::take(&mut driver.notes),
    };
    drop(s);
    Ok((driver.result, stats))
}

/// An integrator failure without a source location in the residual form
/// names the algebraic unknowns it solves implicitly (its loops), at the
/// first one's declaration.
fn implicit_context(model: &Model, sys: &System, e: SimError) -> SimError {
    if e.span.is_some()
        || sys.form != Form::Dae
        || sys.nr == 0
        || !e.message.starts_with("integrator failed")
    {
        return e;
    }
    let unknowns = &model.algebraics[..sys.nr.min(model.algebraics.len())];
    let mut names: Vec<String> = unknowns
        .iter()
        .take(6)
        .map(|v| format!("`{}`", v.name))
        .collect();
    if unknowns.len() > names.len() {
        names.push(format!("… ({} in all)", unknowns.len()));
    }
    let span = unknowns.first().and_then(|v| v.span);
    SimError {
        message: format!(
            "{}; the algebraic unknowns solved implicitly: {}",
            e.message,
            names.join(", ")
        ),
        ..e
    }
    .at(span)
}

/// The per-run state of event handling and recording.
pub struct Driver {
    sys: Rc<RefCell<System>>,
    /// Name and span of each state, to name one that blows up.
    states: Vec<(String, Option<causa_base::Span>)>,
    /// Name and span of each discrete variable, to name one that keeps
    /// changing in the event iteration.
    discretes: Vec<(String, Option<causa_base::Span>)>,
    /// The span of the equation each zero crossing comes from.
    crossing_spans: Vec<Option<causa_base::Span>>,
    pub atol: Vec<f64>,
    start: f64,
    stop: f64,
    interval: Option<f64>,
    next_grid: u64,
    max_event_iterations: usize,
    max_events: u64,
    /// `(start, interval, indicator, next k)` per time event.
    schedule: Vec<(f64, Option<f64>, Option<usize>, u64)>,
    /// Sign of each zero crossing since the last event; 0 = masked.
    signs: Vec<f64>,
    /// Per zero crossing, the error bound of its value at the last event
    /// when the value was inside it ([`System::crossing_bounds`]), else 0:
    /// such a crossing's sign there is the arithmetic's, not the model's,
    /// and it crosses only when it passes the bound on the other side
    /// ([`Driver::reset_signs`]).
    bands: Vec<f64>,
    /// The sign a crossing at exactly zero counts as (its relation's value
    /// there, `Model::zero_crossing_sides`); 0: unknown, masked.
    zero_sides: Vec<f64>,
    z: Vec<f64>,
    pub result: SimResult,
    pub event_times: Vec<f64>,
    recorded: Vec<bool>,
    /// Per delayed expression, the delay times after which its changes at
    /// events are time events (`solve::Delays::events`).
    delay_events: Vec<Vec<f64>>,
    /// The run-time checks (`assert`, `terminate`) and their values.
    checks: Vec<causa_ir::solve::Assertion>,
    check_values: Vec<f64>,
    /// Warnings given (once per assertion, MLS 8.3.7).
    warned: Vec<bool>,
    pub notes: Vec<SimNote>,
    /// A `terminate` ended the run.
    terminated: bool,
    /// The discrete `terminal()` reads (`Model::terminal`).
    terminal: Option<usize>,
    /// The last event left a crossing in progress: the next step ends
    /// just after it ([`Driver::crossing_in_progress`]).
    probe_after: Option<f64>,
    /// The algebraic variables' names, and the denominators of their
    /// divisions at the last accepted point (pole monitoring).
    algebraic_names: Vec<String>,
    poles_prev: Vec<f64>,
    /// The crossing the last `locate` found, and per event the crossing
    /// that caused it (`None`: a time event).
    located: Option<usize>,
    event_sources: Vec<Option<usize>>,
    /// `CAUSA_TRACE=events`: print every event's time, cause and the
    /// discrete values it changed.
    trace_events: bool,
}

/// Time events closer than this to `t` are one instant: schedules computed
/// as `start + k·interval` with different intervals (a clock and its
/// sub-clocks, MLS 16.5.2) round differently at the instants they share.
fn coincidence(t: f64) -> f64 {
    1e-12 * t.abs().max(1.0)
}

/// Zeno detection: this many state events of one crossing within
/// `ZENO_WINDOW` of the run's time span is an accumulation point, not a
/// resolvable sequence (a run would need more than 1e7 such events to
/// reach its stop time); friction that sticks and slips settles within
/// fewer.
const ZENO_EVENTS: usize = 200;
const ZENO_WINDOW: f64 = 1e-6;

/// The look-ahead after an event whose crossing is in progress: far
/// below the run's resolution, far above round-off at `t`.
fn probe_step(t: f64, span: f64) -> f64 {
    (1e-10 * span).max(1e-9 * t.abs()).max(1e-14)
}

fn sgn(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The absolute tolerance of an unknown the error test leaves out.
const UNCHECKED_ATOL: f64 = 1e100;

impl Driver {
    pub fn new(model: &Model, sys: Rc<RefCell<System>>, config: &SimConfig) -> Driver {
        let s = sys.borrow();
        let mut nominal: Vec<f64> = model.states.iter().map(|v| v.nominal.abs()).collect();
        if s.form == Form::Dae {
            nominal.extend(model.algebraics[..s.nr].iter().map(|v| v.nominal.abs()));
        }
        let mut atol: Vec<f64> = nominal
            .iter()
            .map(|n| config.tolerance * n.max(1e-12))
            .collect();
        // Time derivatives among the residual form's unknowns are left out
        // of the local error test (`DaeForm::derivative_unknowns`): an
        // absolute tolerance no error reaches. They are still solved for in
        // every step; the Newton iteration's convergence is judged on the
        // values they are derived from.
        if s.form == Form::Dae
            && let Some(dae) = &model.dae
        {
            for (k, &is_derivative) in dae.derivative_unknowns.iter().enumerate() {
                if is_derivative && s.nx + k < atol.len() {
                    atol[s.nx + k] = UNCHECKED_ATOL;
                }
            }
        }
        let mut names: Vec<String> = Vec::new();
        let mut recorded = Vec::new();
        for v in model
            .states
            .iter()
            .chain(&model.algebraics)
            .chain(&model.discretes)
        {
            let keep = !v.name.starts_with('$');
            recorded.push(keep);
            if keep {
                names.push(v.name.clone());
            }
        }
        names.extend(model.output_names.iter().cloned());
        let nz = s.nz;
        drop(s);
        Driver {
            states: model
                .states
                .iter()
                .map(|v| (v.name.clone(), v.span))
                .collect(),
            discretes: model
                .discretes
                .iter()
                .map(|v| (v.name.clone(), v.span))
                .collect(),
            crossing_spans: {
                let p = &model.zero_crossings;
                let mut spans = vec![None; p.n_out as usize];
                for inst in &p.insts {
                    if let causa_ir::solve::Op::Store { index, .. } = inst.op
                        && let Some(s) = spans.get_mut(index as usize)
                    {
                        *s = inst.span;
                    }
                }
                spans
            },
            sys,
            atol,
            start: config.start,
            stop: config.stop,
            interval: config.interval,
            next_grid: 1,
            max_event_iterations: config.max_event_iterations,
            max_events: config.max_events,
            schedule: model
                .time_events
                .iter()
                .map(|e| (e.start, e.interval, e.indicator.map(|d| d as usize), 0))
                .collect(),
            signs: vec![0.0; nz],
            bands: vec![0.0; nz],
            zero_sides: (0..nz)
                .map(|k| model.zero_crossing_sides.get(k).copied().unwrap_or(0.0))
                .collect(),
            z: vec![0.0; nz],
            result: {
                // The output grid's points (both sides of events add rows
                // later), bounded so a tiny interval does not reserve more
                // than the run could fill.
                let rows = config
                    .interval
                    .filter(|&dt| dt > 0.0)
                    .map(|dt| ((config.stop - config.start) / dt).ceil() + 2.0)
                    .filter(|r| r.is_finite() && *r > 0.0)
                    .map_or(0, |r| r.min(1e6) as usize);
                SimResult::with_capacity(names, rows)
            },
            event_times: Vec::new(),
            recorded,
            delay_events: model
                .delays
                .as_ref()
                .map(|d| d.events.clone())
                .unwrap_or_default(),
            check_values: vec![1.0; model.assertions.len()],
            warned: vec![false; model.assertions.len()],
            checks: model.assertions.clone(),
            notes: Vec::new(),
            terminated: false,
            terminal: model.terminal.map(|d| d as usize),
            probe_after: None,
            algebraic_names: model.algebraics.iter().map(|v| v.name.clone()).collect(),
            poles_prev: Vec::new(),
            located: None,
            event_sources: Vec::new(),
            trace_events: std::env::var("CAUSA_TRACE")
                .is_ok_and(|v| v.split(',').any(|t| t == "events")),
        }
    }

    /// The algebraic variables' program outputs and the denominators of
    /// its divisions at `(t, u)`: `(head, denominators)` in one vector split
    /// at `ny`. Empty when nothing is monitored.
    fn pole_values(&mut self, t: f64, u: &[f64]) -> (Vec<f64>, usize) {
        let mut s = self.sys.borrow_mut();
        if s.pole_spans.is_empty() {
            return (Vec::new(), 0);
        }
        let n_head = s.ny;
        let mut out = vec![0.0; n_head + s.pole_spans.len()];
        s.pole_denominators(t, u, &mut out);
        (out, n_head)
    }

    /// A denominator of an algebraic variable's division that changed sign
    /// in the step `(t0, t1]` where the variable's value grows without
    /// bound (a pole, not a removable or guarded division): an error naming
    /// the variable, the division's span and the time.
    fn check_poles(
        &mut self,
        stepper: &dyn Stepper,
        t0: f64,
        t1: f64,
        u1: &[f64],
        before: Option<f64>,
    ) -> Result<(), SimError> {
        let (v1, n_head) = self.pole_values(t1, u1);
        if v1.is_empty() {
            return Ok(());
        }
        let prev = std::mem::replace(&mut self.poles_prev, v1[n_head..].to_vec());
        if prev.len() != v1.len() - n_head {
            return Ok(());
        }
        let changed: Vec<usize> = (0..prev.len())
            .filter(|&k| sgn(prev[k]) * sgn(v1[n_head + k]) < 0.0)
            .collect();
        if changed.is_empty() {
            return Ok(());
        }
        let n = u1.len();
        let mut buf = vec![0.0; n];
        let mut at = |this: &mut Self, t: f64| -> Result<Vec<f64>, SimError> {
            stepper.interpolate(t, &mut buf)?;
            Ok(this.pole_values(t, &buf).0)
        };
        let head0 = at(self, t0)?;
        for k in changed {
            let s0 = sgn(prev[k]);
            let (mut a, mut b) = (t0, t1);
            let tol = 1e-13 * t1.abs().max(1.0);
            while b - a > tol {
                let c = 0.5 * (a + b);
                if c <= a || c >= b {
                    break;
                }
                if sgn(at(self, c)?[n_head + k]) == s0 {
                    a = c;
                } else {
                    b = c;
                }
            }
            let tp = 0.5 * (a + b);
            if before.is_some_and(|te| tp >= te) {
                continue;
            }
            let delta = probe_step(tp, self.stop - self.start).max(4.0 * tol);
            let left = at(self, tp - delta)?;
            let right = at(self, tp + delta)?;
            let blown = (0..n_head).find(|&j| {
                let scale = 1.0 + head0[j].abs() + v1[j].abs();
                [left[j], right[j]]
                    .iter()
                    .any(|y| !y.is_finite() || y.abs() > 1e6 * scale)
            });
            if let Some(j) = blown {
                let name = self.algebraic_names.get(j).cloned().unwrap_or_default();
                let span = self.sys.borrow().pole_spans[k];
                return Err(SimError::new(format!(
                    "the variable `{name}` passes through a pole: a division by a value that changes sign ({name} = {:e} just before, {:e} just after)",
                    left[j], right[j]
                ))
                .at(span)
                .at_time(tp));
            }
        }
        Ok(())
    }

    /// Indices of the checks that do not hold at `(t, u)` (continuous ones
    /// only with `continuous_only`), leaving out warnings already given.
    fn failing_checks(&mut self, t: f64, u: &[f64], continuous_only: bool) -> Vec<usize> {
        if self.checks.is_empty() {
            return Vec::new();
        }
        let mut v = std::mem::take(&mut self.check_values);
        self.sys.borrow_mut().assertion_checks(t, u, &mut v);
        let failing = (0..self.checks.len())
            .filter(|&k| {
                let c = &self.checks[k];
                v[k] == 0.0
                    && c.checked
                    && (c.continuous || !continuous_only)
                    && !(c.kind == AssertionKind::Warning && self.warned[k])
            })
            .collect();
        self.check_values = v;
        failing
    }

    /// Act on the checks that fail at `t`: an error ends the run with the
    /// assertion's message, a warning is noted once, a `terminate` ends
    /// the run successfully at `t` (MLS 8.3.7, 8.3.8).
    fn act_on_checks(&mut self, t: f64, failing: &[usize]) -> Result<(), SimError> {
        for &k in failing {
            let c = &self.checks[k];
            match c.kind {
                AssertionKind::Error => {
                    return Err(SimError::new(format!("assertion failed: {}", c.message))
                        .at(c.span)
                        .at_time(t));
                }
                AssertionKind::Warning => {
                    self.warned[k] = true;
                    self.notes.push(SimNote {
                        kind: NoteKind::Warning,
                        message: c.message.clone(),
                        span: c.span,
                        time: t,
                    });
                }
                AssertionKind::Terminate => {
                    if !self.terminated {
                        self.terminated = true;
                        self.notes.push(SimNote {
                            kind: NoteKind::Terminated,
                            message: c.message.clone(),
                            span: c.span,
                            time: t,
                        });
                    }
                }
            }
        }
        if self.terminated {
            self.stop = t;
        }
        Ok(())
    }

    /// The earliest time in `(t0, t1]` where one of the continuous checks
    /// that fail at `t1` stops holding, by bisection on the step's dense
    /// output, with the checks failing there.
    fn locate_check(
        &mut self,
        stepper: &dyn Stepper,
        t0: f64,
        t1: f64,
        failing: &[usize],
    ) -> Result<(f64, Vec<usize>), SimError> {
        let n = stepper.u().len();
        let mut buf = vec![0.0; n];
        let mut vals = vec![0.0; self.checks.len()];
        let mut fails_at = |t: f64, this: &mut Self| -> Result<bool, SimError> {
            stepper.interpolate(t, &mut buf)?;
            this.sys.borrow_mut().assertion_checks(t, &buf, &mut vals);
            Ok(failing.iter().any(|&k| vals[k] == 0.0))
        };
        let (mut a, mut b) = (t0, t1);
        let tol = 1e-13 * t1.abs().max(1.0);
        while b - a > tol {
            let c = 0.5 * (a + b);
            if c <= a || c >= b {
                break;
            }
            if fails_at(c, self)? {
                b = c;
            } else {
                a = c;
            }
        }
        stepper.interpolate(b, &mut buf)?;
        let at_b = self.failing_checks(b, &buf, true);
        let at_b: Vec<usize> = at_b.into_iter().filter(|k| failing.contains(k)).collect();
        Ok((
            b,
            if at_b.is_empty() {
                failing.to_vec()
            } else {
                at_b
            },
        ))
    }

    fn record(&mut self, t: f64, u: &[f64]) {
        let mut s = self.sys.borrow_mut();
        let (nx, ny, nd, n_out) = (s.nx, s.ny, s.nd, s.n_out);
        let mut y = vec![0.0; ny];
        s.algebraics(t, u, &mut y);
        let mut out = vec![0.0; n_out];
        s.outputs(t, u, &mut out);
        let mut row = Vec::with_capacity(nx + ny + nd + n_out);
        let all = u[..nx].iter().chain(&y).chain(&s.d);
        for (v, keep) in all.zip(&self.recorded) {
            if *keep {
                row.push(*v);
            }
        }
        row.extend(out);
        drop(s);
        self.result.push(t, &row);
    }

    fn next_time_event(&self) -> Option<(f64, usize)> {
        self.schedule
            .iter()
            .enumerate()
            .filter_map(|(i, &(start, interval, _, k))| match interval {
                Some(dt) => Some((start + k as f64 * dt, i)),
                None if k == 0 => Some((start, i)),
                None => None,
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    fn eval_z(&mut self, t: f64, u: &[f64]) {
        let mut z = std::mem::take(&mut self.z);
        self.sys.borrow_mut().zero_crossings(t, u, &mut z);
        self.z = z;
    }

    /// Reset the zero-crossing signs after an event. A crossing at exactly
    /// zero takes the side its relation's value has there (`w > 0` at `w =
    /// 0` is false, the negative side), so leaving zero to the other side
    /// is an event (MLS 8.5: the relation changes); one whose side is
    /// unknown is masked until it leaves zero.
    ///
    /// A crossing the event changed (the one that caused it, one whose
    /// relation changed in the event iteration, or any at the initial
    /// event) whose value is within its error bound
    /// ([`System::crossing_bounds`]: the rounding of its expression and of
    /// the algebraics it reads) keeps the side its relation took at the
    /// event, but crosses only where it passes that bound on the other
    /// side: inside the bound the sign is rounding, and events on it
    /// alternate without time passing (an ideal diode at `s = ±1.6e-14`
    /// after a commutation, 200 events within 6e-16 s, where its current
    /// rises from 0 in either mode's arithmetic). Once it leaves the bound
    /// on its own side it crosses at zero again (`Driver::run`). A
    /// crossing the event left alone is located at its zero as before,
    /// however near it is (a second rotational clock's tick 3 ulps after
    /// the first's: delayed to its bound, it moved the ticks of
    /// LogicalSample and one of them past a coinciding time event).
    fn reset_signs(&mut self, t: f64, u: &[f64], source: Option<usize>) {
        let before = self.signs.clone();
        self.eval_z(t, u);
        for ((s, &z), &side) in self.signs.iter_mut().zip(&self.z).zip(&self.zero_sides) {
            *s = if z == 0.0 { side } else { sgn(z) };
        }
        self.bands.iter_mut().for_each(|b| *b = 0.0);
        let changed: Vec<usize> = (0..self.z.len())
            .filter(|&k| before[k] == 0.0 || before[k] != self.signs[k] || source == Some(k))
            .collect();
        if changed.is_empty() {
            return;
        }
        let bounds = self.sys.borrow_mut().crossing_bounds(t, u);
        for k in changed {
            let (z, b) = (self.z[k], bounds[k]);
            // No finite bound (a singular Jacobian): the sign as computed.
            if b.is_finite() && b > 0.0 && z.abs() <= b {
                self.bands[k] = b;
            }
        }
    }

    /// Event iteration to a fixed point (MLS 8.6). Returns whether anything changed.
    fn iterate(&mut self, t: f64, u: &mut [f64], indicators: &[usize]) -> Result<bool, SimError> {
        let mut s = self.sys.borrow_mut();
        let (nx, nd) = (s.nx, s.nd);
        // MLS 8.5: at an event relations are evaluated literally; they are
        // held again at the fixed point (below).
        s.release_relations();
        for &i in indicators {
            s.d[i] = 1.0;
        }
        let mut out = vec![0.0; nx + nd];
        let mut changed = false;
        let mut converged = false;
        let mut changing = Vec::new();
        for _ in 0..self.max_event_iterations {
            s.update(t, u, &mut out);
            if out.iter().any(|v| !v.is_finite())
                && u.iter().chain(&s.d).all(|v| v.is_finite())
                && let Some((what, span)) = s.explain_nonfinite_update(t, u)
            {
                return Err(
                    SimError::new(format!("the event update is not finite: {what}"))
                        .at(span)
                        .at_time(t),
                );
            }
            let same_x = out[..nx] == u[..nx];
            let same_d = out[nx..] == s.d[..];
            if same_x && same_d {
                converged = true;
                break;
            }
            changed = true;
            changing = (0..nd).filter(|&i| out[nx + i] != s.d[i]).collect();
            if self.trace_events {
                let what: Vec<String> = changing
                    .iter()
                    .map(|&i| {
                        let name = self.discretes.get(i).map_or("?", |(n, _)| n.as_str());
                        format!("{name} {} -> {}", s.d[i], out[nx + i])
                    })
                    .collect();
                eprintln!("  pass: {}", what.join(", "));
            }
            u[..nx].copy_from_slice(&out[..nx]);
            s.d.copy_from_slice(&out[nx..]);
            // Indicators hold `edge(sample(...))`: true on the first pass only.
            for &i in indicators {
                s.d[i] = 0.0;
            }
            // The discretes computed from discretes alone follow this
            // pass's values before the algebraics are solved for the next
            // one (`Model::discrete_refresh`).
            s.refresh_discretes(t, u);
            // MLS 8.6: at an event the whole system is solved with the new
            // discrete values before the next pass reads it, so the
            // residual form's algebraic unknowns (an ideal switch's `s`)
            // follow a changed mode within the same instant: the next
            // pass sees their new values (a diode that turns off when a
            // transistor turns on), and the right limit recorded is
            // consistent. A mode on the way to the fixed point may have no
            // solution: the old values stay, and the restart solves the
            // final one (reporting a failure there).
            if s.form == Form::Dae && s.nr > 0 {
                Self::solve_algebraics(&mut s, t, u, "pass", self.trace_events);
            }
        }
        if !converged {
            let named: Vec<&(String, Option<causa_base::Span>)> = changing
                .iter()
                .filter_map(|&i| self.discretes.get(i))
                .collect();
            let names: Vec<String> = named.iter().map(|(n, _)| format!("`{n}`")).collect();
            return Err(SimError::new(format!(
                "event iteration did not reach a fixed point in {} iterations{}",
                self.max_event_iterations,
                if names.is_empty() {
                    String::new()
                } else {
                    format!("; still changing: {}", names.join(", "))
                }
            ))
            .at(named.first().and_then(|(_, s)| *s))
            .at_time(t));
        }
        // The right limit: the algebraic unknowns of the residual form
        // follow the relations and discretes of the fixed point (MLS 8.6),
        // also when no discrete changed, as when only a relation crossed
        // (a ramp that starts: its derivative, and the voltages computed
        // from it, change at the instant). Without this the row recorded
        // after the event kept the values from before it. A failure keeps
        // the old values; the integrator's restart reports it.
        if s.form == Form::Dae && s.nr > 0 {
            Self::solve_algebraics(&mut s, t, u, "after the event", self.trace_events);
        }
        if u.iter().any(|v| !v.is_finite()) {
            return Err(SimError::new("the event update produced a non-finite state").at_time(t));
        }
        s.hold_relations(t, u);
        Ok(changed)
    }

    /// Solve the residual form's algebraic unknowns `u[nx..]` at `t` with
    /// the states, discretes and relations as they are; a failure keeps
    /// the old values (a mode on the way to the fixed point may have no
    /// solution; the integrator's restart reports a final one that has
    /// none).
    fn solve_algebraics(s: &mut System, t: f64, u: &mut [f64], when: &str, trace: bool) {
        let saved = u.to_vec();
        let nx = s.nx;
        if let Err(e) = crate::algebraic::newton_from(s, t, u, nx) {
            if trace {
                eprintln!(
                    "  {when} at t={t:e}: the algebraics keep their values: {}",
                    e.message
                );
            }
            u.copy_from_slice(&saved);
        }
    }

    /// The initial event: update to a fixed point at the start time (time
    /// events at the start included), then record the first row.
    pub fn initial_event(&mut self, t0: f64, u: &mut [f64]) -> Result<(), SimError> {
        let mut indicators = Vec::new();
        while let Some((te, i)) = self.next_time_event() {
            if te > t0 + coincidence(t0) {
                break;
            }
            if te >= t0 - coincidence(t0)
                && let Some(ind) = self.schedule[i].2
            {
                indicators.push(ind);
            }
            self.schedule[i].3 += 1;
        }
        // The initialization (`initial()` holds) comes first; the samples
        // at the start time are the first event after it, at the same
        // instant (MLS 8.6: `when initial() ... elsewhen sample(0, T)`
        // fires both branches at t = 0, one after the other).
        if !indicators.is_empty() {
            self.iterate(t0, u, &[])?;
        }
        self.iterate(t0, u, &indicators)?;
        self.clear_indicators(&indicators);
        self.record(t0, u);
        self.sys.borrow_mut().record_delays(t0, u);
        let failing = self.failing_checks(t0, u, false);
        self.act_on_checks(t0, &failing)?;
        self.reset_signs(t0, u, None);
        let (v, n_head) = self.pole_values(t0, u);
        self.poles_prev = v.get(n_head..).map(<[f64]>::to_vec).unwrap_or_default();
        Ok(())
    }

    fn clear_indicators(&mut self, indicators: &[usize]) {
        let mut s = self.sys.borrow_mut();
        for &i in indicators {
            s.d[i] = 0.0;
        }
    }

    fn emit_grid_until(
        &mut self,
        stepper: &dyn Stepper,
        t_end: f64,
        inclusive: bool,
    ) -> Result<(), SimError> {
        let Some(dt) = self.interval else {
            return Ok(());
        };
        let n = stepper.u().len();
        let mut buf = vec![0.0; n];
        loop {
            let tg = self.start + self.next_grid as f64 * dt;
            let tg = if tg > self.stop - 1e-12 * dt {
                self.stop
            } else {
                tg
            };
            let due = if inclusive { tg <= t_end } else { tg < t_end };
            if !due || tg > self.stop {
                break;
            }
            // A long step spans many output points, each an evaluation
            // of the algebraics: the deadline is looked at before each.
            self.check_deadline(tg)?;
            stepper.interpolate(tg, &mut buf)?;
            self.record(tg, &buf);
            if tg >= self.stop {
                self.next_grid = u64::MAX / 2;
                break;
            }
            self.next_grid += 1;
        }
        Ok(())
    }

    /// Skip grid points at exactly `t` (the event rows cover them).
    fn skip_grid_at(&mut self, t: f64) {
        if let Some(dt) = self.interval {
            while self.start + self.next_grid as f64 * dt <= t * (1.0 + 1e-14) {
                self.next_grid += 1;
            }
        }
    }

    /// Locate the earliest zero crossing in the last step: `(t_event, index)`.
    fn locate(&mut self, stepper: &dyn Stepper, t0: f64, t1: f64) -> Result<Option<f64>, SimError> {
        let crossed: Vec<usize> = (0..self.signs.len())
            .filter(|&k| {
                let s = self.signs[k];
                s != 0.0
                    && if self.bands[k] > 0.0 {
                        self.z[k] * s < -self.bands[k]
                    } else {
                        sgn(self.z[k]) != s
                    }
            })
            .collect();
        if crossed.is_empty() {
            return Ok(None);
        }
        let n = stepper.u().len();
        let mut buf = vec![0.0; n];
        let mut zbuf = vec![0.0; self.z.len()];
        let mut best = t1;
        let mut found = false;
        // The time resolution of the step: half a double's spacing at its
        // scale (at most one spacing of the doubles at its end; a normal
        // number after a start at 0 unless the step is subnormal itself).
        let res = 0.5 * f64::EPSILON * t0.abs().max(t1.abs());
        for k in crossed {
            let s0 = self.signs[k];
            // A crossing inside its error bound after the last event
            // crosses where it passes the bound (`Driver::reset_signs`).
            let band = self.bands[k];
            // At its zero the relation has its new value when the zero's
            // side is the new one (`time >= 0.5` at `time = 0.5`), its old
            // one otherwise (`time > 0.5` is still false there; MLS 8.5:
            // the event's relations take their new values, so the event
            // is at the first time where the relation has changed).
            let zero_is_new = band == 0.0 && self.zero_sides[k] * s0 < 0.0;
            let changed = |g: f64| g < 0.0 || (g == 0.0 && zero_is_new);
            let mut g = |t: f64| -> Result<f64, SimError> {
                stepper.interpolate(t, &mut buf)?;
                self.sys.borrow_mut().zero_crossings(t, &buf, &mut zbuf);
                Ok(zbuf[k] * s0 + band)
            };
            // Illinois: `a` keeps the old value of the relation (g > 0, or
            // its zero on the old side), `b` the new.
            let (mut a, mut ga) = (t0, g(t0)?.max(f64::MIN_POSITIVE));
            let gt = g(best.min(t1))?;
            if !changed(gt) {
                // Not crossed before the best root found so far.
                continue;
            }
            let (mut b, mut gb) = (best.min(t1), gt.min(-f64::MIN_POSITIVE));
            let mut side = 0;
            for _ in 0..200 {
                // Trial points keep the resolution from both ends, and the
                // bracket narrows to it: `b` is then the first time the step
                // resolves where the relation has changed. A root at an
                // output point is located there exactly; from a crossing
                // function exactly 0 at `t0` (`time > 0` at a start at 0) the
                // secant point was `t0` plus a subnormal (4.6e-313 s in an
                // MSL thyristor bridge, a time XLA flushes to 0), and a
                // bracket narrowed to a fixed tolerance ended anywhere
                // within it after the root.
                let lo = (a + res).max(a.next_up());
                let hi = (b - res).min(b.next_down());
                if lo > hi {
                    break;
                }
                let mut c = (ga * b - gb * a) / (ga - gb);
                if !(c > a && c < b) {
                    c = 0.5 * (a + b);
                }
                let c = c.max(lo).min(hi);
                let gc = g(c)?;
                if changed(gc) {
                    b = c;
                    gb = gc.min(-f64::MIN_POSITIVE);
                    if side == -1 {
                        ga *= 0.5;
                    }
                    side = -1;
                } else {
                    a = c;
                    ga = gc.max(f64::MIN_POSITIVE);
                    if side == 1 {
                        gb *= 0.5;
                    }
                    side = 1;
                }
            }
            best = b;
            found = true;
            self.located = Some(k);
        }
        Ok(found.then_some(best))
    }

    fn event(
        &mut self,
        stepper: &mut dyn Stepper,
        te: f64,
        indicators: &[usize],
    ) -> Result<(), SimError> {
        let n = stepper.u().len();
        let mut u = vec![0.0; n];
        stepper.interpolate(te, &mut u)?;
        self.emit_grid_until(stepper, te, false)?;
        self.skip_grid_at(te);
        self.record(te, &u);
        let before = self.sys.borrow_mut().record_delays(te, &u);
        let trace = self.trace_events.then(|| self.sys.borrow().d.clone());
        self.iterate(te, &mut u, indicators)?;
        self.clear_indicators(indicators);
        if let Some(before) = trace {
            let s = self.sys.borrow();
            let changed: Vec<String> = before
                .iter()
                .zip(&s.d)
                .enumerate()
                .filter(|(_, (a, b))| a != b)
                .map(|(i, (a, b))| {
                    let name = self.discretes.get(i).map_or("?", |(n, _)| n.as_str());
                    format!("{name} {a} -> {b}")
                })
                .collect();
            eprintln!(
                "event t={te:e} crossing={:?} time-events={indicators:?}: {}",
                self.located,
                changed.join(", ")
            );
        }
        self.record(te, &u);
        let after = self.sys.borrow_mut().record_delays_side(te, &u, true);
        self.schedule_delayed_changes(te, &before, &after);
        self.event_times.push(te);
        let source = if indicators.is_empty() {
            self.located.take()
        } else {
            None
        };
        self.event_sources.push(source);
        let failing = self.failing_checks(te, &u, false);
        self.act_on_checks(te, &failing)?;
        // Events that accumulate: ZENO_EVENTS state events of one crossing
        // in a window far shorter than the run resolves (a Zeno point, a
        // sliding mode; mode changes of friction that settle involve
        // several crossings).
        let n = self.event_times.len();
        let window = |this: &Self| te - this.event_times[n - 1 - ZENO_EVENTS];
        let accumulate = source.is_some()
            && n > ZENO_EVENTS
            && self.event_sources[n - 1 - ZENO_EVENTS..]
                .iter()
                .all(|s| *s == source)
            && window(self) < ZENO_WINDOW * (self.stop - self.start);
        if accumulate || n as u64 > self.max_events {
            // Accumulating events all come from one crossing; in a storm
            // the crossing nearest zero is the one that keeps firing.
            self.eval_z(te, &u);
            let near = if accumulate {
                source
            } else {
                (0..self.z.len()).min_by(|&a, &b| self.z[a].abs().total_cmp(&self.z[b].abs()))
            };
            let what = if accumulate {
                format!(
                    "events accumulate (Zeno behaviour or chattering): {} events within {:e} s",
                    ZENO_EVENTS,
                    window(self)
                )
            } else {
                format!(
                    "more than {} events (an event storm or Zeno behaviour)",
                    self.max_events
                )
            };
            return Err(SimError::new(format!(
                "{what}{}",
                near.map_or(String::new(), |i| format!(
                    "; zero crossing {i} keeps firing (value {:e})",
                    self.z[i]
                ))
            ))
            .at(near.and_then(|i| self.crossing_spans.get(i).copied().flatten()))
            .at_time(te));
        }
        stepper.restart(te, &u)?;
        self.reset_signs(te, &u, source);
        let (v, n_head) = self.pole_values(te, &u);
        self.poles_prev = v.get(n_head..).map(<[f64]>::to_vec).unwrap_or_default();
        self.probe_after = self.crossing_in_progress(te, &u).then_some(te);
        Ok(())
    }

    /// A delayed expression that changes only at events and changed at
    /// `te`: its delayed values change at `te + delayTime`, time events
    /// (MLS 3.7.4.1 with 8.5). Fired one-time events are dropped first.
    fn schedule_delayed_changes(&mut self, te: f64, before: &[f64], after: &[f64]) {
        let mut new = Vec::new();
        for (k, times) in self.delay_events.iter().enumerate() {
            if before.get(k) != after.get(k) {
                new.extend(times.iter().map(|dt| te + dt));
            }
        }
        if new.is_empty() {
            return;
        }
        self.schedule
            .retain(|&(_, interval, _, k)| interval.is_some() || k == 0);
        for t in new {
            if t <= self.stop && !self.schedule.iter().any(|e| e.1.is_none() && e.0 == t) {
                self.schedule.push((t, None, None, 0));
            }
        }
    }

    /// Whether a zero crossing sits at zero (to round-off) at the event
    /// instant `t` and moves across it at once (a ball that bounced at
    /// `h = -1e-18` rising): the next step must then be short, or it may
    /// cross zero and come back unseen (two sign changes in one step).
    fn crossing_in_progress(&mut self, t: f64, u: &[f64]) -> bool {
        if self.z.is_empty() {
            return false;
        }
        let mut s = self.sys.borrow_mut();
        let nx = s.nx;
        if nx == 0 {
            return false;
        }
        let mut xdot = vec![0.0; nx];
        s.state_derivatives(t, u, &mut xdot);
        let dt = probe_step(t, self.stop - self.start);
        let mut ahead = u.to_vec();
        for (a, d) in ahead.iter_mut().zip(&xdot) {
            *a += dt * d;
        }
        let mut z1 = vec![0.0; self.z.len()];
        s.zero_crossings(t + dt, &ahead, &mut z1);
        drop(s);
        self.z
            .iter()
            .zip(&z1)
            // It moves across zero by more than round-off (a relation
            // between two values that are both zero, `v = 1e-67`, does
            // not move).
            .any(|(&z0, &z1)| {
                z1.is_finite()
                    && sgn(z1) != sgn(z0)
                    && sgn(z1) != 0.0
                    && (z1 - z0).abs() > z0.abs()
                    && z1.abs() > 1e-30
            })
    }

    /// The wall-time limit (`--wall-limit`), kept by the system.
    pub fn check_deadline(&self, t: f64) -> Result<(), SimError> {
        self.sys.borrow().check_deadline(t)
    }

    /// Consumes the time events at the instant `te`: their indicators.
    fn due(&mut self, te: f64) -> Vec<usize> {
        let mut indicators = Vec::new();
        while let Some((tn, i)) = self.next_time_event() {
            if tn > te + coincidence(te) {
                break;
            }
            if let Some(ind) = self.schedule[i].2 {
                indicators.push(ind);
            }
            self.schedule[i].3 += 1;
        }
        indicators
    }

    /// A failed step where a state changes far faster than the run's time
    /// span allows (a finite-time blow-up, a pole): that state by name.
    fn blowup(&self, stepper: &dyn Stepper, e: &SimError) -> Option<SimError> {
        let (t, u) = (stepper.t(), stepper.u());
        let mut s = self.sys.borrow_mut();
        let mut f = vec![0.0; s.n_unknowns()];
        s.rhs(t, &u, &mut f);
        let rate = |i: usize| f[i].abs() / (self.atol[i] + u[i].abs());
        let i = (0..s.nx.min(self.states.len()))
            .filter(|&i| rate(i).is_finite())
            .max_by(|&a, &b| rate(a).total_cmp(&rate(b)))?;
        if rate(i) * (self.stop - self.start) <= 1e4 {
            return None;
        }
        let (name, span) = &self.states[i];
        Some(
            SimError::new(format!(
                "the state `{name}` grows without bound ({name} = {:e}, der({name}) = {:e}): {}",
                u[i], f[i], e.message
            ))
            .at(*span)
            .at_time(t),
        )
    }

    /// The delayed expressions at three points inside the step from `t0`
    /// to `t1`, from the stepper's interpolation: a long step in a quiet
    /// stretch (a delayed signal not yet read) left the history too coarse
    /// for the cubic that reads it later. An event inside the step drops
    /// those after its instant (`DelayHistory::record`'s restart).
    fn record_delays_inside(
        &mut self,
        stepper: &dyn Stepper,
        t0: f64,
        t1: f64,
    ) -> Result<(), SimError> {
        if !self.sys.borrow().has_delays() {
            return Ok(());
        }
        let mut buf = vec![0.0; stepper.u().len()];
        for k in 1..4 {
            let tk = t0 + (t1 - t0) * f64::from(k) / 4.0;
            if tk > t0 && tk < t1 {
                stepper.interpolate(tk, &mut buf)?;
                self.sys.borrow_mut().record_delays(tk, &buf);
            }
        }
        Ok(())
    }

    /// Integrate from the stepper's time to the stop time.
    pub fn run(&mut self, stepper: &mut dyn Stepper) -> Result<(), SimError> {
        while stepper.t() < self.stop && !self.terminated {
            let t0 = stepper.t();
            self.check_deadline(t0)?;
            let time_event = self.next_time_event().filter(|&(te, _)| te <= self.stop);
            let mut t_limit = time_event.map_or(self.stop, |(te, _)| te.min(self.stop));
            if let Some(te) = self.probe_after.take() {
                t_limit = t_limit.min(te + probe_step(te, self.stop - self.start));
            }
            if let Err(e) = stepper.step(t_limit) {
                // A trial point where `f` was not finite explains the failure.
                let s = self.sys.borrow();
                if let Some((t, u)) = &s.first_nonfinite
                    && let Some((what, span)) = s.explain_nonfinite(*t, u)
                {
                    return Err(SimError::new(format!(
                        "the right-hand side is not finite: {what} ({})",
                        e.message
                    ))
                    .at(span)
                    .at_time(*t));
                }
                drop(s);
                return Err(self.blowup(&*stepper, &e).unwrap_or(e).at_time(t0));
            }
            self.sys.borrow_mut().first_nonfinite = None;
            let t1 = stepper.t();
            let u1 = stepper.u();
            if u1.iter().any(|v| !v.is_finite()) {
                return Err(SimError::new("the state became non-finite").at_time(t1));
            }
            self.record_delays_inside(&*stepper, t0, t1)?;
            // A check that stops holding inside the step: where, first.
            let failing = self.failing_checks(t1, &u1, true);
            let failed_at = if failing.is_empty() {
                None
            } else {
                Some(self.locate_check(&*stepper, t0, t1, &failing)?)
            };
            self.eval_z(t1, &u1);
            let crossing = self.locate(stepper, t0, t1)?;
            if let Some((tf, failing)) = failed_at
                && crossing.is_none_or(|te| tf < te)
            {
                let errors = failing
                    .iter()
                    .any(|&k| self.checks[k].kind == AssertionKind::Error);
                if errors {
                    self.emit_grid_until(stepper, tf, false)?;
                    let mut u = vec![0.0; u1.len()];
                    stepper.interpolate(tf, &mut u)?;
                    self.record(tf, &u);
                }
                self.act_on_checks(tf, &failing)?;
            }
            if let Some(te) = crossing {
                self.check_poles(&*stepper, t0, t1, &u1, Some(te))?;
                // A crossing at a time event's instant is one event with it.
                let indicators = match time_event {
                    Some((tt, _)) if (te - tt).abs() <= coincidence(tt) => self.due(tt),
                    _ => Vec::new(),
                };
                self.event(stepper, te, &indicators)?;
                if self.terminated {
                    break;
                }
                continue;
            }
            // Unmask crossings that have left the band.
            for (s, &z) in self.signs.iter_mut().zip(&self.z) {
                if *s == 0.0 && z != 0.0 {
                    *s = sgn(z);
                }
            }
            // A crossing that has left its error bound on its own side
            // crosses at zero again.
            for ((b, &s), &z) in self.bands.iter_mut().zip(&self.signs).zip(&self.z) {
                if *b > 0.0 && z * s > *b {
                    *b = 0.0;
                }
            }
            if let Some((te, _)) = time_event
                && t1 >= te
            {
                self.check_poles(&*stepper, t0, t1, &u1, Some(te))?;
                let indicators = self.due(te);
                self.event(stepper, te, &indicators)?;
                if self.terminated {
                    break;
                }
                continue;
            }
            self.sys.borrow_mut().record_delays(t1, &u1);
            let n0 = self.result.len();
            if self.interval.is_some() {
                self.emit_grid_until(stepper, t1, true)?;
            } else {
                self.record(t1, &u1);
            }
            // A recorded value that is not finite (never silently): the
            // variable, and the operation that first made an algebraic so.
            let bad = self.sys.borrow_mut().first_nonfinite_algebraic.take();
            let cell = (n0..self.result.len()).find_map(|k| {
                let row = self.result.row(k);
                let col = row.iter().position(|v| !v.is_finite())?;
                Some((self.result.time[k], col))
            });
            if let Some((t_row, col)) = cell {
                let name = self.result.names.get(col).cloned().unwrap_or_default();
                let (t, why) = match bad {
                    Some((t, u)) => (t, self.sys.borrow_mut().explain_nonfinite_algebraics(t, &u)),
                    None => (t_row, None),
                };
                let (what, span) = why.unwrap_or_else(|| ("no finite cause found".into(), None));
                return Err(
                    SimError::new(format!("the variable `{name}` is not finite: {what}"))
                        .at(span)
                        .at_time(t),
                );
            }
            // A pole stepped over between the recorded points.
            self.check_poles(&*stepper, t0, t1, &u1, None)?;
        }
        if self.interval.is_none() || self.result.time.last() != Some(&self.stop) {
            let u = stepper.u();
            if self.result.time.last() != Some(&stepper.t()) {
                self.record(stepper.t(), &u);
            }
        }
        self.terminal_event(stepper)
    }

    /// MLS 3.7.5: `terminal()` is true at the end of a successful analysis
    /// (the stop time, or a `terminate`): one last event iteration with it
    /// raised, so `when terminal()` bodies run; their values are the last
    /// row (the right limit at the end time, as after any event).
    fn terminal_event(&mut self, stepper: &dyn Stepper) -> Result<(), SimError> {
        let Some(ind) = self.terminal else {
            return Ok(());
        };
        let t = stepper.t();
        let mut u = stepper.u();
        let changed = self.iterate(t, &mut u, &[ind])?;
        self.clear_indicators(&[ind]);
        if changed {
            self.record(t, &u);
        }
        let failing = self.failing_checks(t, &u, false);
        self.act_on_checks(t, &failing)
    }
}
