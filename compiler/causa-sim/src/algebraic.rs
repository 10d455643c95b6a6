//! The stepper for models without states: nothing to integrate, so each
//! step advances time to the next output point (or event limit) and solves
//! the algebraic equations `f(t, y) = 0` there by damped Newton with the AD
//! Jacobian, starting from the previous solution. Between two solutions
//! the dense output is linear. With no unknowns at all (an ODE form whose
//! signals are all explicit) a step only advances time.

use crate::SimError;
use crate::simulate::Stepper;
use crate::system::System;
use std::cell::RefCell;
use std::rc::Rc;

pub struct AlgebraicStepper {
    sys: Rc<RefCell<System>>,
    t: f64,
    u: Vec<f64>,
    t_prev: f64,
    u_prev: Vec<f64>,
    h: f64,
    steps: u64,
}

impl AlgebraicStepper {
    pub fn new(sys: Rc<RefCell<System>>, t0: f64, u0: &[f64], h: f64) -> AlgebraicStepper {
        AlgebraicStepper {
            sys,
            t: t0,
            u: u0.to_vec(),
            t_prev: t0,
            u_prev: u0.to_vec(),
            h: h.max(1e-12),
            steps: 0,
        }
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves `a x = b` (dense, row-major, partial pivoting); `None` if singular.
pub fn lu_solve(a: Vec<f64>, b: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    lu_solve_signed(a, b, n).map(|(x, _)| x)
}

/// [`lu_solve`], with the sign of `det a` (the homotopy's tangent
/// orientation, `homotopy.rs`).
pub fn lu_solve_signed(mut a: Vec<f64>, mut b: Vec<f64>, n: usize) -> Option<(Vec<f64>, f64)> {
    let mut sign = 1.0;
    for col in 0..n {
        let p = (col..n).max_by(|&r, &s| a[r * n + col].abs().total_cmp(&a[s * n + col].abs()))?;
        let scale = (0..n).map(|c| a[p * n + c].abs()).fold(0.0f64, f64::max);
        if a[p * n + col].abs() <= 1e-14 * scale.max(f64::MIN_POSITIVE) {
            return None;
        }
        if p != col {
            for c in 0..n {
                a.swap(p * n + c, col * n + c);
            }
            b.swap(p, col);
            sign = -sign;
        }
        let pv = a[col * n + col];
        if pv < 0.0 {
            sign = -sign;
        }
        for r in col + 1..n {
            let f = a[r * n + col] / pv;
            if f != 0.0 {
                for c in col..n {
                    a[r * n + c] -= f * a[col * n + c];
                }
                b[r] -= f * b[col];
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let mut s = b[r];
        for c in r + 1..n {
            s -= a[r * n + c] * x[c];
        }
        x[r] = s / a[r * n + r];
    }
    Some((x, sign))
}

/// The time derivatives of the residual form's algebraic unknowns `u[nx..]`
/// at a consistent point `u` with state derivatives `xdot`: the constraint
/// `0 = g(t, x, z)` differentiated along the solution, `g_z ż = -(g_t + g_x
/// ẋ)`, its right side a difference quotient over `delta` (exact where `g`
/// is linear in `t` and `x`: the sources and networks of circuits). `None`
/// when `g_z` is singular or a value is not finite.
pub fn algebraic_rates(
    sys: &mut System,
    t: f64,
    u: &[f64],
    xdot: &[f64],
    delta: f64,
) -> Option<Vec<f64>> {
    let total = u.len();
    let nx = xdot.len();
    let n = total - nx;
    let mut f0 = vec![0.0; total];
    sys.rhs(t, u, &mut f0);
    let mut ahead = u.to_vec();
    for (a, d) in ahead.iter_mut().zip(xdot) {
        *a += delta * d;
    }
    let mut f1 = vec![0.0; total];
    sys.rhs(t + delta, &ahead, &mut f1);
    let rhs: Vec<f64> = (nx..total).map(|i| -(f1[i] - f0[i]) / delta).collect();
    let (jac, _) = sys.algebraic_jacobian(t, u);
    let dz = lu_solve(jac, rhs, n)?;
    dz.iter().all(|v| v.is_finite()).then_some(dz)
}

/// Damped Newton on `f(t, u) = 0` (the system's residual-form `f`).
pub fn newton(sys: &mut System, t: f64, u: &mut [f64]) -> Result<(), SimError> {
    newton_from(sys, t, u, 0)
}

/// Damped Newton on the rows `first..` of `f(t, u) = 0` for the unknowns
/// `u[first..]` (with `first = nx` in the semi-explicit residual form: the
/// algebraic equations for the algebraic variables, the states fixed).
///
/// When Newton's iterations end without a solution (the one they start
/// from has no continuation: a fold of the solution branch), the Newton
/// homotopy's path from the start is tracked to a root
/// ([`crate::homotopy`]) and Newton polishes it.
pub fn newton_from(sys: &mut System, t: f64, u: &mut [f64], first: usize) -> Result<(), SimError> {
    solve_from(sys, t, u, first, false)
}

/// [`newton_from`]; `strict`: a solution of the damped Newton counts only
/// where it [`solves`] the equations (else the homotopy is tracked, and
/// its solution must too): past the end of a branch, the kink where it
/// ended is within the damped Newton's acceptance at the end of its
/// iterations.
pub fn solve_from(
    sys: &mut System,
    t: f64,
    u: &mut [f64],
    first: usize,
    strict: bool,
) -> Result<(), SimError> {
    let start = u.to_vec();
    let loose = || {
        SimError::new("the algebraic equations have no solution near the previous one (only to a residual of 1e-8 of the unknowns)")
            .at_time(t)
    };
    let e = match damped_newton(sys, t, u, first) {
        Ok(()) if !strict || solves(sys, t, u, first) => return Ok(()),
        Ok(()) => {
            u.copy_from_slice(&start);
            loose()
        }
        Err(Failure::Other(e)) => return Err(e),
        Err(Failure::NoSolution(e)) => e,
    };
    let total = u.len();
    let n = total - first;
    let mut full = start.clone();
    let mut out = vec![0.0; total];
    let mut e_col = vec![0.0; total];
    let mut col = vec![0.0; total];
    let mut deadline = false;
    let mut eval = |z: &[f64], r: &mut [f64], jac: &mut [f64]| -> bool {
        if deadline || sys.check_deadline(t).is_err() {
            deadline = true;
            return false;
        }
        full[first..].copy_from_slice(z);
        sys.rhs(t, &full, &mut out);
        r.copy_from_slice(&out[first..]);
        for k in 0..n {
            e_col.iter_mut().for_each(|v| *v = 0.0);
            e_col[first + k] = 1.0;
            sys.jvp(t, &full, &e_col, &mut col);
            for i in 0..n {
                jac[i * n + k] = col[first + i];
            }
        }
        r.iter().chain(jac.iter()).all(|v| v.is_finite())
    };
    let Some(z) = crate::homotopy::track(&start[first..], &mut eval) else {
        sys.check_deadline(t)?;
        return Err(e);
    };
    let mut w = start;
    w[first..].copy_from_slice(&z);
    match damped_newton(sys, t, &mut w, first) {
        Ok(()) if !strict || solves(sys, t, &w, first) => {
            u.copy_from_slice(&w);
            Ok(())
        }
        Ok(()) => Err(e),
        Err(Failure::Other(e2)) => Err(e2),
        Err(Failure::NoSolution(_)) => Err(e),
    }
}

/// Damped Newton alone on the rows `first..` (no homotopy): `Ok(true)`
/// with `u` solved to a residual norm of at most 1e-10 (1 + |u|) (the
/// first test of [`damped_newton`]; not the 1e-8 it accepts at the end of
/// its iterations, which a kink of a limiter beyond the end of a branch
/// meets: 1.4e-7 V past an op-amp's fold), `Ok(false)` when there is no
/// such solution near the start (the branch it starts on has no point
/// here), `Err` for any other failure.
pub fn local_solution(
    sys: &mut System,
    t: f64,
    u: &mut [f64],
    first: usize,
) -> Result<bool, SimError> {
    match damped_newton(sys, t, u, first) {
        Ok(()) => Ok(solves(sys, t, u, first)),
        Err(Failure::NoSolution(_)) => Ok(false),
        Err(Failure::Other(e)) => Err(e),
    }
}

/// Whether `u` solves the rows `first..` to a residual norm of at most
/// 1e-10 (1 + |u|) (see [`local_solution`]).
pub fn solves(sys: &mut System, t: f64, u: &[f64], first: usize) -> bool {
    let mut full = vec![0.0; u.len()];
    sys.rhs(t, u, &mut full);
    norm(&full[first..]) <= 1e-10 * (1.0 + norm(&u[first..]))
}

/// Why [`damped_newton`] failed: its iterations ended without a solution
/// (a fold, a local minimum of the residual), or anything else (a
/// non-finite value, a singular system, the deadline).
enum Failure {
    NoSolution(SimError),
    Other(SimError),
}

impl From<SimError> for Failure {
    fn from(e: SimError) -> Failure {
        Failure::Other(e)
    }
}

fn damped_newton(sys: &mut System, t: f64, u: &mut [f64], first: usize) -> Result<(), Failure> {
    let total = u.len();
    let n = total - first;
    if n == 0 {
        return Ok(());
    }
    let mut full = vec![0.0; total];
    let mut eval = |sys: &mut System, u: &[f64], r: &mut [f64]| {
        sys.rhs(t, u, &mut full);
        r.copy_from_slice(&full[first..]);
    };
    let mut r = vec![0.0; n];
    eval(sys, u, &mut r);
    let mut rn = norm(&r);
    if !rn.is_finite() {
        return Err(Failure::Other(nonfinite(
            sys,
            t,
            u,
            "the algebraic equations evaluate to a non-finite value at the start of their solution",
        )));
    }
    let mut jac = vec![0.0; n * n];
    let mut e = vec![0.0; total];
    let mut col = vec![0.0; total];
    for _ in 0..50 {
        if rn <= 1e-10 * (1.0 + norm(&u[first..])) {
            return Ok(());
        }
        sys.check_deadline(t)?;
        for k in 0..n {
            if k % 64 == 63 {
                sys.check_deadline(t)?;
            }
            e.iter_mut().for_each(|v| *v = 0.0);
            e[first + k] = 1.0;
            sys.jvp(t, u, &e, &mut col);
            if col[first..].iter().any(|v| !v.is_finite()) {
                let m = "the Jacobian of the algebraic equations is not finite";
                return Err(Failure::Other(
                    match sys.explain_nonfinite_jvp(t, u, &e) {
                        Some((what, span)) => SimError::new(format!("{m}: {what}")).at(span),
                        None => SimError::new(m),
                    }
                    .at_time(t),
                ));
            }
            for i in 0..n {
                jac[i * n + k] = col[first + i];
            }
        }
        let rhs: Vec<f64> = r.iter().map(|v| -v).collect();
        let du = match lu_solve(jac.clone(), rhs.clone(), n) {
            Some(du) => du,
            // A singular Jacobian at a poor starting point (a product with
            // a zero factor): a Levenberg-Marquardt step (JᵀJ + μI) du = -Jᵀr.
            None => {
                let mut jtj = vec![0.0; n * n];
                let mut jtr = vec![0.0; n];
                for i in 0..n {
                    for k in 0..n {
                        let jik = jac[i * n + k];
                        if jik != 0.0 {
                            jtr[k] += jik * rhs[i];
                            for l in 0..n {
                                jtj[k * n + l] += jik * jac[i * n + l];
                            }
                        }
                    }
                }
                let trace: f64 = (0..n).map(|k| jtj[k * n + k]).sum::<f64>() / n as f64;
                let mu = 1e-6 * trace.max(1e-12);
                for k in 0..n {
                    jtj[k * n + k] += mu;
                }
                lu_solve(jtj, jtr, n).ok_or_else(|| {
                    SimError::new(
                        "the algebraic equations are singular (their Jacobian has no full rank)",
                    )
                    .at_time(t)
                })?
            }
        };
        let mut lambda = 1.0;
        let mut trial = u.to_vec();
        loop {
            for i in 0..n {
                trial[first + i] = u[first + i] + lambda * du[i];
            }
            eval(sys, &trial, &mut r);
            let tn = norm(&r);
            if tn.is_finite() && (tn < rn || lambda < 1e-4) {
                rn = tn;
                break;
            }
            if lambda < 1e-4 {
                return Err(Failure::Other(nonfinite(
                    sys,
                    t,
                    &trial,
                    "the algebraic equations evaluate to a non-finite value near the solution",
                )));
            }
            lambda *= 0.5;
        }
        u.copy_from_slice(&trial);
        if norm(&du) * lambda <= 1e-12 * (1.0 + norm(&u[first..])) && rn.is_finite() {
            return Ok(());
        }
    }
    if rn <= 1e-8 * (1.0 + norm(&u[first..])) {
        return Ok(());
    }
    Err(Failure::NoSolution(
        SimError::new(format!(
            "the algebraic equations have no solution near the previous one (residual norm {rn:e} after 50 Newton iterations)"
        ))
        .at_time(t),
    ))
}

/// `message`, with the operation that first produced a non-finite value
/// at `u` and its span when the trace finds one.
pub fn nonfinite(sys: &System, t: f64, u: &[f64], message: &str) -> SimError {
    match sys.explain_nonfinite(t, u) {
        Some((what, span)) => SimError::new(format!("{message}: {what}"))
            .at(span)
            .at_time(t),
        None => SimError::new(message).at_time(t),
    }
}

impl Stepper for AlgebraicStepper {
    fn t(&self) -> f64 {
        self.t
    }

    fn u(&self) -> Vec<f64> {
        self.u.clone()
    }

    fn step(&mut self, t_stop: f64) -> Result<(), SimError> {
        let mut t_new = (self.t + self.h).min(t_stop);
        if t_stop - t_new < 1e-9 * self.h {
            t_new = t_stop;
        }
        let mut u = self.u.clone();
        newton(&mut self.sys.borrow_mut(), t_new, &mut u)?;
        self.t_prev = self.t;
        self.u_prev = std::mem::replace(&mut self.u, u);
        self.t = t_new;
        self.steps += 1;
        Ok(())
    }

    /// The solution at `t` inside the last step: Newton from the linear
    /// interpolation of its ends. The unknowns are functions of time
    /// through the equations, not lines: a linear value beside the
    /// explicit signals evaluated at `t` (a sine source) breaks the
    /// equations between the step's ends (session 15:
    /// CharacteristicThyristors' `R3.v` 7.1e-3 V off `R3.p.v - R3.n.v` at
    /// output points after an event moved the step grid), and a crossing
    /// located on the line is off the equations' instant. The step's ends
    /// are returned as they are; relations are held between events (MLS
    /// 8.5), so the solve stays on the step's branch.
    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), SimError> {
        let dt = self.t - self.t_prev;
        let w = if dt > 0.0 {
            ((t - self.t_prev) / dt).clamp(0.0, 1.0)
        } else {
            1.0
        };
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.u_prev[i] + w * (self.u[i] - self.u_prev[i]);
        }
        if w > 0.0 && w < 1.0 && !out.is_empty() {
            newton(&mut self.sys.borrow_mut(), t, out)?;
        }
        Ok(())
    }

    fn restart(&mut self, t: f64, u: &[f64]) -> Result<(), SimError> {
        let mut u = u.to_vec();
        newton(&mut self.sys.borrow_mut(), t, &mut u)?;
        self.t = t;
        self.t_prev = t;
        self.u_prev = u.clone();
        self.u = u;
        Ok(())
    }

    fn steps(&self) -> u64 {
        self.steps
    }
}
