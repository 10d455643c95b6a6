//! diffsol's implicit integrators (BDF, ESDIRK34, TR-BDF2) as [`Stepper`]s,
//! fed the forward-mode AD Jacobian through `rhs_implicit(rhs, jvp)` and,
//! for the residual form, the constant mass matrix `∂F/∂xdot`.
//!
//! One solver serves the whole run: after an event the state is moved back
//! to the event time (`state_mut_back`), replaced, and made consistent
//! (`set_consistent` for a mass matrix), which restarts the method at
//! first order.

use crate::SimError;
use crate::simulate::{Driver, Method, Stepper};
use crate::system::{Form, System};
use diffsol::error::OdeSolverError;
use diffsol::{
    DiffsolError, NalgebraMat, NalgebraVec, NewtonNonlinearSolver, NoLineSearch, OdeBuilder,
    OdeEquationsImplicit, OdeSolverConfig, OdeSolverMethod, OdeSolverProblem, OdeSolverStopReason,
    Vector,
};
use std::cell::RefCell;
use std::rc::Rc;

type M = NalgebraMat<f64>;
type LS = crate::sparse_lu::SparseLu;

fn err(e: diffsol::DiffsolError) -> SimError {
    SimError::new(format!("integrator failed: {e}"))
}

struct DiffsolStepper<'a, Eqn: OdeEquationsImplicit<T = f64, V = NalgebraVec<f64>>, S> {
    solver: S,
    problem: &'a OdeSolverProblem<Eqn>,
    sys: Rc<RefCell<System>>,
    has_mass: bool,
    steps: u64,
    /// A stop time within diffsol's round-off of the current time counts as
    /// reached (diffsol refuses to step to it): the stepper stands there.
    snapped: Option<f64>,
    /// No step since the last restart: the state is the only point known.
    restarted: bool,
    /// A step failed inside the method (step size too small, error test
    /// or Newton failures, a singular iteration matrix): another method may
    /// continue from the last accepted point.
    failed: bool,
    /// `CAUSA_TRACE=steps`: print every accepted step's time and size.
    trace: bool,
}

impl<'a, Eqn, S> DiffsolStepper<'a, Eqn, S>
where
    Eqn: OdeEquationsImplicit<T = f64, V = NalgebraVec<f64>, M = M, C = diffsol::NalgebraContext>
        + 'a,
    S: OdeSolverMethod<'a, Eqn>,
{
    /// After the method's Newton failed inside a step of the residual form
    /// (its steps shrinking to nothing): whether the algebraic unknowns'
    /// branch ends just ahead (a fold: an op-amp's `noEvent` limiter with
    /// positive feedback, whose saturated branch ends where the capacitor
    /// voltage crosses the threshold). There the DAE's solution continues
    /// on another branch, a jump of the algebraic unknowns at fixed states
    /// that no step of the method can take. Ahead of the last accepted
    /// point along its derivatives (`x + δ ẋ`, `z + δ ż`), the damped
    /// Newton of the algebraic equations from the old branch is tried at
    /// growing `δ` (fourfold from the step size) until it has no
    /// solution; the end of the branch by bisection between the last `δ`
    /// with one and the first without (to a relative 1e-12 of the time);
    /// there the other branch is found ([`crate::algebraic::newton_from`]:
    /// the Newton homotopy) and the method restarts. `Ok(false)` when the
    /// branch does not end before `t_stop` (no fold: the failure stands).
    fn past_fold(&mut self, t_stop: f64) -> Result<bool, SimError> {
        let (t0, y0, dy0, h) = {
            let st = self.solver.state();
            (
                st.t,
                st.y.batch_as_slice(0).to_vec(),
                st.dy.batch_as_slice(0).to_vec(),
                st.h.abs(),
            )
        };
        let nx = self.sys.borrow().nx;
        let ahead = |d: f64| -> Vec<f64> { y0.iter().zip(&dy0).map(|(y, v)| y + d * v).collect() };
        let span = t_stop - t0;
        if span <= 0.0 {
            return Ok(false);
        }
        let solved = |sys: &mut System, d: f64| -> Result<bool, SimError> {
            let mut u = ahead(d);
            crate::algebraic::local_solution(sys, t0 + d, &mut u, nx)
        };
        let mut lo = 0.0;
        let mut d = h.max(1e-14 * t0.abs().max(1.0)).min(span);
        let hi = loop {
            if !solved(&mut self.sys.borrow_mut(), d)? {
                break d;
            }
            if d >= span {
                return Ok(false);
            }
            lo = d;
            d = (4.0 * d).min(span);
        };
        let mut hi = hi;
        while hi - lo > 1e-12 * (t0 + hi).abs().max(1.0) {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if solved(&mut self.sys.borrow_mut(), mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // The other branch: a solution to [`crate::algebraic::solves`]'
        // tolerance (just past the end, the kink where the old branch
        // ended is within the damped Newton's acceptance at the end of its
        // iterations), else the distance past the last point with a
        // solution doubled until there is one.
        let (t, u) = loop {
            let t = t0 + hi;
            let mut u = ahead(hi);
            let mut sys = self.sys.borrow_mut();
            if crate::algebraic::solve_from(&mut sys, t, &mut u, nx, true).is_ok() {
                break (t, u);
            }
            if hi >= span {
                return Ok(false);
            }
            hi = (lo + 2.0 * (hi - lo)).min(span);
        };
        if self.trace {
            eprintln!(
                "fold at t={t:.12e} (the last step at t={t0:.12e}): the algebraic unknowns continue on another branch"
            );
        }
        self.restart(t, &u)?;
        self.steps += 1;
        Ok(true)
    }
}

impl<'a, Eqn, S> Stepper for DiffsolStepper<'a, Eqn, S>
where
    Eqn: OdeEquationsImplicit<T = f64, V = NalgebraVec<f64>, M = M, C = diffsol::NalgebraContext>
        + 'a,
    S: OdeSolverMethod<'a, Eqn>,
{
    fn t(&self) -> f64 {
        let t = self.solver.state().t;
        self.snapped.map_or(t, |s| s.max(t))
    }

    fn u(&self) -> Vec<f64> {
        self.solver.state().y.clone_as_vec()
    }

    fn step(&mut self, t_stop: f64) -> Result<(), SimError> {
        // A stop time closer than rounding: reached (diffsol would fail
        // with a step size that is too small trying to cover it).
        if t_stop > self.t() && t_stop - self.t() <= 1e-12 * t_stop.abs().max(1.0) {
            self.snapped = Some(t_stop);
            return Ok(());
        }
        if t_stop > self.t() {
            match self.solver.set_stop_time(t_stop) {
                Ok(()) => {}
                Err(DiffsolError::OdeSolverError(OdeSolverError::StopTimeAtCurrentTime)) => {
                    self.snapped = Some(t_stop);
                    return Ok(());
                }
                Err(e) => return Err(err(e)),
            }
        }
        self.restarted = false;
        let reason = match self.solver.step() {
            Ok(reason) => reason,
            Err(e) => {
                let newton = matches!(
                    e,
                    DiffsolError::OdeSolverError(
                        OdeSolverError::TooManyNonlinearSolverFailures { .. }
                            | OdeSolverError::StepSizeTooSmall { .. }
                    )
                );
                if newton && self.has_mass && self.past_fold(t_stop)? {
                    return Ok(());
                }
                self.failed = true;
                return Err(err(e));
            }
        };
        match reason {
            OdeSolverStopReason::InternalTimestep
            | OdeSolverStopReason::TstopReached
            | OdeSolverStopReason::RootFound(..) => {}
        }
        self.steps += 1;
        if self.trace {
            let (st, stats) = (self.solver.state(), self.solver.get_statistics());
            eprintln!(
                "step {} t={:.12e} h={:.3e} order={} error_test_failures={} newton_failures={} newton_iterations={}",
                self.steps,
                st.t,
                st.h,
                self.solver.order(),
                stats.number_of_error_test_failures,
                stats.number_of_nonlinear_solver_fails,
                stats.number_of_nonlinear_solver_iterations
            );
        }
        Ok(())
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), SimError> {
        if t >= self.t() || self.restarted {
            out.copy_from_slice(self.solver.state().y.batch_as_slice(0));
            return Ok(());
        }
        let v = self.solver.interpolate(t).map_err(err)?;
        out.copy_from_slice(v.batch_as_slice(0));
        Ok(())
    }

    fn restart(&mut self, t: f64, u: &[f64]) -> Result<(), SimError> {
        self.snapped = None;
        self.restarted = true;
        // Standing at a snapped stop time (a rounding ahead of the solver):
        // the restart moves the state there.
        let ahead = t > self.solver.state().t;
        if !ahead {
            self.solver.state_mut_back(t).map_err(err)?;
        }
        let ctx = *self.problem.context();
        let n = u.len();
        let mut state = self.solver.state_mut();
        if ahead {
            *state.t = t;
        }
        let nx = self.sys.borrow().nx;
        let mut y = u.to_vec();
        if self.has_mass {
            crate::algebraic::newton_from(&mut self.sys.borrow_mut(), t, &mut y, nx)
                .map_err(|e| e.at_time(t))?;
        }
        // The derivatives at the (consistent) state: xdot = f_x in the
        // semi-explicit form, 0 in the algebraic rows (as diffsol's
        // consistent initialization leaves them).
        let mut dy = vec![0.0; n];
        self.sys.borrow_mut().rhs(t, &y, &mut dy);
        if self.has_mass {
            dy[nx..].iter_mut().for_each(|v| *v = 0.0);
        }
        state.y.copy_from(&NalgebraVec::from_slice(&y, ctx));
        state.dy.copy_from(&NalgebraVec::from_slice(&dy, ctx));
        if self.has_mass {
            let mut newton = NewtonNonlinearSolver::new(LS::default(), NoLineSearch);
            if let Err(e) = state.set_consistent(self.problem, &mut newton) {
                // diffsol's plain (undamped, modified) Newton from the point
                // the damped Newton above made consistent: its failure is
                // the iteration's, not the point's.
                if self.trace {
                    eprintln!(
                        "restart at t={t:e}: diffsol's consistent initialization failed ({e}); the damped Newton's point kept"
                    );
                }
                state.y.copy_from(&NalgebraVec::from_slice(&y, ctx));
                state.dy.copy_from(&NalgebraVec::from_slice(&dy, ctx));
            }
            // The algebraic rows' derivatives (diffsol's consistent
            // initialization leaves them 0, "solved for in the first
            // step"): the restarted method's first step predicts the
            // algebraics from them, and its error test measures the
            // prediction's miss. With 0, a source that starts to move at
            // the event (a gate current's ramp: 7e5 V/s in the gate's
            // voltage) is missed by `h ż`, within an absolute tolerance of
            // 1e-12 only for steps below 1e-18 s, under diffsol's smallest
            // step (2.2e-16 s): BDF failed with a step size too small at
            // the pulse of MSL SimpleTriacCircuit (tolerance 1e-12).
            let y: Vec<f64> = state.y.batch_as_slice(0).to_vec();
            let mut dy: Vec<f64> = state.dy.batch_as_slice(0).to_vec();
            let delta = f64::EPSILON.sqrt() * t.abs().max(state.h.abs());
            if let Some(dz) = crate::algebraic::algebraic_rates(
                &mut self.sys.borrow_mut(),
                t,
                &y,
                &dy[..nx],
                delta,
            ) {
                dy[nx..].copy_from_slice(&dz);
                state.dy.copy_from(&NalgebraVec::from_slice(&dy, ctx));
            }
        }
        // Start the restarted method with a modest step.
        let h = *state.h;
        *state.h = h.abs().min(1e-3 * t.abs().max(1.0)).max(1e-10);
        Ok(())
    }

    fn steps(&self) -> u64 {
        self.steps
    }
}

/// Run `driver` with a diffsol method from `(t0, u0)`. Returns the steps taken.
pub fn run(
    sys: &Rc<RefCell<System>>,
    driver: &mut Driver,
    method: Method,
    rtol: f64,
    atol: &[f64],
    t0: f64,
    u0: &[f64],
) -> Result<u64, SimError> {
    let (form, mass) = {
        let s = sys.borrow();
        (s.form, s.mass.clone())
    };
    let has_mass = form == Form::Dae;
    let mut init = u0.to_vec();
    if has_mass {
        // Consistent algebraic variables from a robust Newton first: the
        // integrators' own (plain LU) fails on a start where a factor is
        // zero (a flow of 0 multiplying an enthalpy).
        let nx = sys.borrow().nx;
        crate::algebraic::newton_from(&mut sys.borrow_mut(), t0, &mut init, nx)
            .map_err(|e| e.at_time(t0))?;
    }
    let (s1, s2) = (sys.clone(), sys.clone());
    let builder = OdeBuilder::<M>::new()
        .t0(t0)
        .rtol(rtol)
        .atol(atol.to_vec())
        .h0(1e-6 * t0.abs().max(1.0))
        .rhs_implicit(
            move |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| s1.borrow_mut().rhs(t, x, y),
            move |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
                s2.borrow_mut().jvp(t, x, v, y)
            },
        )
        .init(
            move |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&init),
            u0.len(),
        );
    if has_mass {
        let problem = builder
            .mass(
                move |v: &[f64], _p: &[f64], _t: f64, beta: f64, y: &mut [f64]| {
                    if beta == 0.0 {
                        y.iter_mut().for_each(|e| *e = 0.0);
                    } else {
                        y.iter_mut().for_each(|e| *e *= beta);
                    }
                    for &(i, j, m) in &mass {
                        y[i] += m * v[j];
                    }
                },
            )
            .build()
            .map_err(err)?;
        drive(&problem, sys, driver, method, has_mass)
    } else {
        let problem = builder.build().map_err(err)?;
        drive(&problem, sys, driver, method, has_mass)
    }
}

fn drive<Eqn>(
    problem: &OdeSolverProblem<Eqn>,
    sys: &Rc<RefCell<System>>,
    driver: &mut Driver,
    method: Method,
    has_mass: bool,
) -> Result<u64, SimError>
where
    Eqn: OdeEquationsImplicit<T = f64, V = NalgebraVec<f64>, M = M, C = diffsol::NalgebraContext>,
{
    macro_rules! stepper {
        ($solver:expr) => {{
            let mut solver = $solver.map_err(err)?;
            // The run is bounded by the wall-time limit and the event
            // count, not by diffsol's default of 5000 steps in all.
            *solver.config_mut().as_base_mut().maximum_number_timesteps = 50_000_000;
            DiffsolStepper {
                solver,
                problem,
                sys: sys.clone(),
                has_mass,
                steps: 0,
                snapped: None,
                restarted: false,
                failed: false,
                trace: std::env::var("CAUSA_TRACE")
                    .is_ok_and(|v| v.split(',').any(|s| s == "steps")),
            }
        }};
    }
    match method {
        Method::Esdirk34 => {
            let mut st = stepper!(problem.esdirk34::<LS>());
            driver.run(&mut st)?;
            Ok(st.steps)
        }
        Method::TrBdf2 => {
            let mut st = stepper!(problem.tr_bdf2::<LS>());
            driver.run(&mut st)?;
            Ok(st.steps)
        }
        Method::Auto => {
            // BDF, and where it fails inside a step (a step size too small
            // at a stiff switching instant, repeated error test failures)
            // ESDIRK34 from the last accepted point for the rest of the run:
            // its stages stay stable where BDF's history extrapolates badly.
            let mut bdf = stepper!(problem.bdf::<LS>());
            match driver.run(&mut bdf) {
                Ok(()) => Ok(bdf.steps),
                Err(e) if bdf.failed => {
                    let (t, u) = (bdf.t(), bdf.u());
                    let mut esdirk = stepper!(problem.esdirk34::<LS>());
                    esdirk.restart(t, &u).map_err(|_| e.clone())?;
                    sys.borrow_mut().method_switch = Some((t, e.message.clone()));
                    driver.run(&mut esdirk)?;
                    Ok(bdf.steps + esdirk.steps)
                }
                Err(e) => Err(e),
            }
        }
        _ => {
            let mut st = stepper!(problem.bdf::<LS>());
            driver.run(&mut st)?;
            Ok(st.steps)
        }
    }
}
