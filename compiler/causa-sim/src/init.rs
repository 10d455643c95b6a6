//! The initialization solve (MLS 8.6): the initial equations that start
//! values do not settle form `r(x_free) = 0`, read with the algebraics and
//! state derivatives that the model computes from `x`. Newton with a
//! watchdog (full steps while they pay off within a few iterations, else
//! back to the last good point and halving the step until `|r|` decreases)
//! with a forward-difference Jacobian and a dense LU with partial pivoting.
//!
//! In the residual form the unknowns also include the algebraics and the
//! state derivatives, and the rows include the residual equations.
//!
//! The Jacobian is by finite differences because `r` composes three
//! programs (right-hand side, algebraics, initial residuals); the AD
//! programs differentiate one program at a time.

use crate::SimError;
use crate::system::{Form, System};
use causa_base::Span;
use causa_ir::solve::Model;

/// Checks the redundant initial equations of an over-determined
/// initialization (MLS 8.6) at the initialized point `u`: each must hold
/// within `1e-6` of the larger side's magnitude plus `1e-8` (the
/// initialization's Newton converges far tighter; the floor is for sides
/// that are zero up to rounding, like a derivative fixed at rest). A
/// violated one fails the run at its span: the initial equations are
/// inconsistent, or the matching left out another equation than the
/// redundant one (it leaves out the first initial equation it cannot
/// match).
pub fn check_redundant(
    model: &Model,
    sys: &mut System,
    t0: f64,
    u: &[f64],
) -> Result<(), SimError> {
    let Some(checks) = &model.initial_checks else {
        return Ok(());
    };
    let mut out = vec![0.0; checks.program.n_out as usize];
    sys.initial_checks(t0, u, &mut out);
    for (k, span) in checks.spans.iter().enumerate() {
        let (a, b) = (out[2 * k], out[2 * k + 1]);
        let bound = 1e-6 * a.abs().max(b.abs()) + 1e-8;
        // NaN sides fail too.
        let holds = (a - b).abs() <= bound;
        if !holds {
            return Err(SimError::new(format!(
                "the initialization is over-determined and this redundant initial equation, left out, does not hold at the solution of the others (its sides are {a} and {b}): the initial equations are inconsistent, or another one is the redundant one"
            ))
            .at(*span)
            .at_time(t0));
        }
    }
    Ok(())
}

/// Solves the initialization system of `model` in place in `u`. In the
/// ODE form the unknowns are the free states; in the residual form they
/// are the free states, the algebraics and the state derivatives, and the
/// residual equations join the initial equations.
///
/// When that fails, the whole initialization system (MLS 8.6) is solved:
/// the free states, every state derivative and every algebraic, with all
/// the model's equations beside the initial ones, from the start values of
/// all of them (MLS 8.6: the start values of the iteration variables are
/// their guesses). Where the reduced problem computes a volume's medium
/// from states `U = m = 0`, the whole one starts from the medium's own
/// `p` and `T` starts. Its solution is then refined by the reduced
/// problem, so the states are consistent with the algebraics the
/// simulation computes from them.
pub fn solve(model: &Model, sys: &mut System, t0: f64, u: &mut [f64]) -> Result<(), SimError> {
    let Some(init) = &model.initial else {
        return Ok(());
    };
    let free: Vec<usize> = init.free.iter().map(|&i| i as usize).collect();
    if free.is_empty() {
        return Ok(());
    }
    let span = init
        .residual
        .insts
        .first()
        .and_then(|i| i.span)
        .or(model.span);
    let names: Vec<String> = free
        .iter()
        .filter_map(|&i| model.states.get(i))
        .map(|v| format!("`{}`", v.name))
        .collect();
    let fail = |m: String| {
        SimError::new(format!("{m}; the free states: {}", names.join(", ")))
            .at(span)
            .at_time(t0)
    };
    let start = u.to_vec();
    let xdot0 = vec![0.0; sys.nx];
    let reduced = solve_reduced(model, sys, t0, &free, &xdot0, u);
    let Err(first) = reduced else {
        return Ok(());
    };
    if init.whole.is_none() {
        return Err(fail(first));
    }
    u.copy_from_slice(&start);
    let xdot = match solve_whole(model, sys, t0, &free, init.homotopy, u) {
        Ok(xdot) => xdot,
        Err((m, at)) => {
            u.copy_from_slice(&start);
            let m = match &sys.whole_compile_error {
                Some(e) => format!("its program did not compile: {e}"),
                None => m,
            };
            // Located where the whole system is not finite, if it is not.
            return Err(SimError::new(format!(
                "{first}; the whole initialization system from the start values: {m}; the free states: {}",
                names.join(", ")
            ))
            .at(at.or(span))
            .at_time(t0));
        }
    };
    let solved = u.to_vec();
    solve_reduced(model, sys, t0, &free, &xdot, u).map_err(|m| {
        u.copy_from_slice(&solved);
        fail(format!(
            "{first}; the whole initialization system from the start values has a solution, but the states do not determine it: {m}"
        ))
    })
}

/// The largest whole initialization system (unknowns) solved at once with
/// the dense Jacobian (its blocks are solved one by one at any size).
const WHOLE_MAX: usize = 1500;

/// The initialization over the free states (and in the residual form the
/// algebraic unknowns and derivatives, from `xdot`), in place in `u`.
fn solve_reduced(
    model: &Model,
    sys: &mut System,
    t0: f64,
    free: &[usize],
    xdot: &[f64],
    u: &mut [f64],
) -> Result<(), String> {
    // A free state that starts at 0 where the initial equations do not
    // evaluate there (a tank's `h = U/m` with `m = U = 0`) is guessed at
    // its nominal value instead; its start is only a guess (MLS 8.6).
    let guesses: Vec<(usize, f64)> = free
        .iter()
        .enumerate()
        .filter(|&(_, &i)| u[i] == 0.0)
        .map(|(c, &i)| (c, model.states.get(i).map_or(1.0, |v| v.nominal)))
        .collect();
    match sys.form {
        Form::Ode => {
            let mut z: Vec<f64> = free.iter().map(|&i| u[i]).collect();
            let mut work = u.to_vec();
            newton(&mut z, &guesses, &[], &mut |z: &[f64], out: &mut [f64]| {
                for (c, &i) in free.iter().enumerate() {
                    work[i] = z[c];
                }
                sys.initial_residuals(t0, &work, out);
            })?;
            for (c, &i) in free.iter().enumerate() {
                u[i] = z[c];
            }
        }
        Form::Dae => {
            let (nx, ny, nf) = (sys.nx, sys.nr, free.len());
            // z = [x_free; y; xdot]
            let mut z: Vec<f64> = free.iter().map(|&i| u[i]).collect();
            z.extend_from_slice(&u[nx..nx + ny]);
            z.extend_from_slice(xdot);
            let mut x = u[..nx].to_vec();
            newton(&mut z, &guesses, &[], &mut |z: &[f64], out: &mut [f64]| {
                for (c, &i) in free.iter().enumerate() {
                    x[i] = z[c];
                }
                let (y, xdot) = z[nf..].split_at(ny);
                let (f, r) = out.split_at_mut(nx + ny);
                sys.residual_with(t0, &x, xdot, y, f);
                sys.initial_residuals_with(t0, &x, xdot, y, r);
            })?;
            for (c, &i) in free.iter().enumerate() {
                u[i] = z[c];
            }
            u[nx..nx + ny].copy_from_slice(&z[nf..nf + ny]);
        }
    }
    Ok(())
}

/// The whole initialization system over `z = [x_free; xdot; y]` (every
/// algebraic), from the start values, scaled by the nominal values; sets
/// the free states (and the residual form's algebraic unknowns) in `u` and
/// returns the derivatives. Where it is not finite at the start values, the
/// operation that is not and its span.
///
/// When the model calls `homotopy(actual, simplified)` and the actual
/// problem fails, the simplified one (λ = 0) is solved from the start
/// values and followed to the actual one (λ = 1) by continuation, each
/// step a Newton solve from the last solution, the step in λ doubled after
/// a success and quartered after a failure (MLS 3.7.4.4).
fn solve_whole(
    model: &Model,
    sys: &mut System,
    t0: f64,
    free: &[usize],
    homotopy: bool,
    u: &mut [f64],
) -> Result<Vec<f64>, (String, Option<Span>)> {
    let (nx, ny, nf) = (sys.nx, sys.ny, free.len());
    let mut z: Vec<f64> = free.iter().map(|&i| u[i]).collect();
    z.extend(std::iter::repeat_n(0.0, nx));
    z.extend(model.algebraics.iter().map(|v| v.start));
    debug_assert_eq!(z.len(), nf + nx + ny);
    let mut scale: Vec<f64> = free
        .iter()
        .map(|&i| model.states.get(i).map_or(1.0, |v| v.nominal))
        .collect();
    scale.extend(model.states.iter().map(|v| v.nominal));
    scale.extend(model.algebraics.iter().map(|v| v.nominal));
    // Where the start values do not evaluate or give a singular Jacobian:
    // the free states that start at 0 and the algebraics that start at 0
    // with a nominal value other than 1, at their nominal values.
    let guesses: Vec<(usize, f64)> = (0..z.len())
        .filter(|&c| z[c] == 0.0 && (c < nf || (c >= nf + nx && scale[c] != 1.0)))
        .map(|c| (c, scale[c]))
        .collect();
    let mut names: Vec<String> = free
        .iter()
        .map(|&i| {
            model
                .states
                .get(i)
                .map_or(String::new(), |v| v.name.clone())
        })
        .collect();
    names.extend(model.states.iter().map(|v| format!("der({})", v.name)));
    names.extend(model.algebraics.iter().map(|v| v.name.clone()));
    let blocks: Vec<(Vec<usize>, Vec<usize>)> = model
        .initial
        .as_ref()
        .map(|i| {
            i.whole_blocks
                .iter()
                .map(|b| {
                    (
                        b.rows.iter().map(|&r| r as usize).collect(),
                        b.cols.iter().map(|&c| c as usize).collect(),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let mut whole = Whole {
        sys,
        t0,
        free,
        x: u[..nx].to_vec(),
        y: vec![0.0; ny + 1],
        scale,
        blocks,
        names,
    };
    let start = z.clone();
    if let Err(actual) = whole.solve(&mut z, 1.0, &guesses) {
        let mut span = None;
        let mut actual = actual;
        if actual.contains("non-finite")
            && let Some((what, at)) = whole.explain(&start)
        {
            actual = format!("{actual} ({what})");
            span = at;
        }
        if !homotopy {
            return Err((actual, span));
        }
        z.copy_from_slice(&start);
        whole.solve(&mut z, 0.0, &guesses).map_err(|m| {
            (
                format!("{actual}; with homotopy's simplified expressions: {m}"),
                span,
            )
        })?;
        let (mut lambda, mut step) = (0.0f64, 0.1f64);
        let mut trial = z.clone();
        while lambda < 1.0 {
            let next = (lambda + step).min(1.0);
            trial.copy_from_slice(&z);
            match whole.solve(&mut trial, next, &[]) {
                Ok(()) => {
                    z.copy_from_slice(&trial);
                    lambda = next;
                    step = (2.0 * step).min(0.5);
                }
                Err(m) => {
                    step /= 4.0;
                    if step < 1e-6 {
                        return Err((
                            format!(
                                "{actual}; the homotopy from the simplified expressions stalls at λ = {lambda}: {m}"
                            ),
                            span,
                        ));
                    }
                }
            }
        }
    }
    for (c, &i) in free.iter().enumerate() {
        u[i] = z[c];
    }
    if whole.sys.form == Form::Dae {
        let nr = whole.sys.nr;
        u[nx..nx + nr].copy_from_slice(&z[nf + nx..nf + nx + nr]);
    }
    Ok(z[nf..nf + nx].to_vec())
}

/// The whole initialization system's evaluation at `z = [x_free; xdot; y]`
/// and a homotopy parameter.
struct Whole<'a> {
    sys: &'a mut System,
    t0: f64,
    free: &'a [usize],
    /// The states (the fixed and defaulted ones as they start).
    x: Vec<f64>,
    /// The algebraics and, after them, λ.
    y: Vec<f64>,
    scale: Vec<f64>,
    /// The BLT blocks (rows, columns of `z`), dependencies first; empty:
    /// the system at once.
    blocks: Vec<(Vec<usize>, Vec<usize>)>,
    /// The unknowns of `z` by name.
    names: Vec<String>,
}

impl Whole<'_> {
    fn set(&mut self, z: &[f64], lambda: f64) -> usize {
        let (nf, ny) = (self.free.len(), self.y.len() - 1);
        for (c, &i) in self.free.iter().enumerate() {
            self.x[i] = z[c];
        }
        let nx = self.x.len();
        self.y[..ny].copy_from_slice(&z[nf + nx..]);
        self.y[ny] = lambda;
        nf
    }

    /// Block by block when the BLT is known, else (or when a block fails)
    /// at once, with the dense Jacobian up to [`WHOLE_MAX`] unknowns.
    fn solve(
        &mut self,
        z: &mut [f64],
        lambda: f64,
        guesses: &[(usize, f64)],
    ) -> Result<(), String> {
        if self.blocks.is_empty() {
            if z.len() > WHOLE_MAX {
                return Err(format!(
                    "{} unknowns without a block structure, more than the {WHOLE_MAX} solved at once",
                    z.len()
                ));
            }
            return self.solve_at_once(z, lambda, guesses);
        }
        let before = z.to_vec();
        let Err(m) = self.solve_blocks(z, lambda, guesses) else {
            return Ok(());
        };
        if z.len() > WHOLE_MAX {
            return Err(m);
        }
        z.copy_from_slice(&before);
        self.solve_at_once(z, lambda, guesses)
            .map_err(|all| format!("{m}; the system at once: {all}"))
    }

    /// Each block's rows for its unknowns, in BLT order, the unknowns of
    /// the blocks before it as solved.
    fn solve_blocks(
        &mut self,
        z: &mut [f64],
        lambda: f64,
        guesses: &[(usize, f64)],
    ) -> Result<(), String> {
        let blocks = std::mem::take(&mut self.blocks);
        let mut full = vec![0.0; z.len()];
        let mut result = Ok(());
        for (rows, cols) in &blocks {
            let mut zb: Vec<f64> = cols.iter().map(|&c| z[c]).collect();
            let gb: Vec<(usize, f64)> = guesses
                .iter()
                .filter_map(|&(c, v)| cols.iter().position(|&k| k == c).map(|p| (p, v)))
                .collect();
            let sb: Vec<f64> = cols.iter().map(|&c| self.scale[c]).collect();
            let r = newton(&mut zb, &gb, &sb, &mut |zb: &[f64], out: &mut [f64]| {
                for (k, &c) in cols.iter().enumerate() {
                    z[c] = zb[k];
                }
                self.whole(z, lambda, &mut full);
                for (k, &r) in rows.iter().enumerate() {
                    out[k] = full[r];
                }
            });
            for (k, &c) in cols.iter().enumerate() {
                z[c] = zb[k];
            }
            if let Err(m) = r {
                let list: Vec<String> = cols
                    .iter()
                    .take(10)
                    .map(|&c| format!("`{}`", self.names[c]))
                    .collect();
                result = Err(format!("the block of {}: {m}", list.join(", ")));
                break;
            }
        }
        self.blocks = blocks;
        result
    }

    fn solve_at_once(
        &mut self,
        z: &mut [f64],
        lambda: f64,
        guesses: &[(usize, f64)],
    ) -> Result<(), String> {
        let scale = std::mem::take(&mut self.scale);
        let r = newton(z, guesses, &scale, &mut |z: &[f64], out: &mut [f64]| {
            self.whole(z, lambda, out);
        });
        self.scale = scale;
        r
    }

    /// The whole initialization system's residuals at `z` and `lambda`.
    fn whole(&mut self, z: &[f64], lambda: f64, out: &mut [f64]) {
        let nf = self.set(z, lambda);
        let nx = self.x.len();
        self.sys
            .initial_whole_with(self.t0, &self.x, &z[nf..nf + nx], &self.y, out);
    }

    fn explain(&mut self, z: &[f64]) -> Option<(String, Option<Span>)> {
        let nf = self.set(z, 1.0);
        let nx = self.x.len();
        self.sys
            .explain_nonfinite_whole(self.t0, &self.x, &z[nf..nf + nx], &self.y)
    }
}

/// Newton on `f(z) = 0` (`f` has as many rows as `z`) with a watchdog
/// (Chamberlain et al.): full steps are taken while `|f|` falls below the
/// last reference point within [`WATCHDOG`] steps; otherwise the iteration
/// returns to the reference and damps (halving the step until `|f|`
/// decreases). Full steps are what bilinear terms need — `v·i` with both
/// zero at the start, a machine's back EMF `w·ψ` — where `|f|` first grows
/// along the step: a decrease test alone stalls on tiny steps there.
///
/// Where `f` is not finite at `z`, the `guesses` (positions and values)
/// replace those entries once before giving up. `scale` (when not empty)
/// is each unknown's typical magnitude (its nominal value), for the
/// difference steps of the Jacobian; otherwise that is taken from `z`.
fn newton(
    z: &mut [f64],
    guesses: &[(usize, f64)],
    scale: &[f64],
    f: &mut dyn FnMut(&[f64], &mut [f64]),
) -> Result<(), String> {
    let n = z.len();
    let norm = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>().sqrt();
    let tol = |z: &[f64], k: f64| k * (1.0 + z.iter().map(|v| v.abs()).fold(0.0, f64::max));
    let mut r = vec![0.0; n];
    f(z, &mut r);
    let mut res = norm(&r);
    let mut guessed = false;
    if !res.is_finite() && !guesses.is_empty() {
        guessed = true;
        let before = z.to_vec();
        for &(c, v) in guesses {
            z[c] = v;
        }
        f(z, &mut r);
        res = norm(&r);
        if !res.is_finite() {
            z.copy_from_slice(&before);
        }
    }
    if !res.is_finite() {
        return Err("the initial equations evaluate to a non-finite value".into());
    }
    // An unknown's typical magnitude: its start value's, at least its
    // nominal where one is given (the Solver IR's nominal is 1 when not
    // given, MLS 4.9 defines no default): a default 1 under a start value
    // of 1e-5 (the Heidler times of a lightning impulse, fixed = false
    // parameters) made the Jacobian's increments 1e-7 absolute, 2 % of a
    // time raised to the 5th power, and Newton stalled at a residual of
    // 0.39 (MSL DemonstrateLightning).
    let typical: Vec<f64> = z
        .iter()
        .enumerate()
        .map(|(c, v)| {
            let nominal = scale.get(c).map_or(1.0, |s| s.abs());
            let given = !scale.is_empty() && nominal != 1.0;
            if *v != 0.0 && v.is_finite() {
                v.abs().max(1e-6).max(if given { nominal } else { 0.0 })
            } else {
                nominal
            }
        })
        .collect();
    let mut jac = vec![0.0; n * n];
    let mut rp = vec![0.0; n];
    let mut trial = z.to_vec();
    // The reference point of the watchdog and the full steps since.
    let (mut z_ref, mut r_ref, mut res_ref) = (z.to_vec(), r.clone(), res);
    let mut relaxed = 0;
    // Converged: one more Newton step, kept if it reduces |f| further (to
    // rounding: a tank filled to its height by an initial equation must
    // not compute a level an ulp-scaled 1e-10 above it).
    let mut converged: Option<(Vec<f64>, f64)> = None;
    for _ in 0..100 {
        if let Some((zc, rc)) = &converged {
            // `res` may be NaN after the extra step: keep it only if smaller.
            if res.partial_cmp(rc) != Some(std::cmp::Ordering::Less) {
                z.copy_from_slice(zc);
            }
            return Ok(());
        }
        if res <= tol(z, 1e-10) {
            if res == 0.0 {
                return Ok(());
            }
            converged = Some((z.to_vec(), res));
        }
        if relaxed >= WATCHDOG {
            // The full steps did not pay off: back to the reference, damped.
            z.copy_from_slice(&z_ref);
            r.copy_from_slice(&r_ref);
            res = res_ref;
        }
        for c in 0..n {
            // Relative to the unknown's scale (its magnitude, or that of its
            // start value: times of 1e-5 s), absolute 1e-7 at zero.
            let h = 1e-7 * z[c].abs().max(typical[c]);
            trial.copy_from_slice(z);
            trial[c] += h;
            f(&trial, &mut rp);
            for k in 0..n {
                jac[k * n + c] = (rp[k] - r[k]) / h;
            }
        }
        let Some(lu) = Lu::factor(&jac, n) else {
            if let Some((zc, _)) = &converged {
                z.copy_from_slice(zc);
                return Ok(());
            }
            // Singular where the guessed unknowns start at 0 (a product
            // `m·h` with `m = 0`): once from the guesses instead.
            if !guessed && !guesses.is_empty() {
                guessed = true;
                trial.copy_from_slice(z);
                for &(c, v) in guesses {
                    if z[c] == 0.0 {
                        trial[c] = v;
                    }
                }
                f(&trial, &mut rp);
                let new = norm(&rp);
                if new.is_finite() {
                    z.copy_from_slice(&trial);
                    r.copy_from_slice(&rp);
                    res = new;
                    (z_ref, r_ref, res_ref) = (z.to_vec(), r.clone(), res);
                    relaxed = 0;
                    continue;
                }
            }
            return Err(
                "the initialization system is singular: the initial equations do not determine the free states".into(),
            );
        };
        let mut step: Vec<f64> = r.iter().map(|v| -v).collect();
        lu.solve(&mut step);
        if relaxed < WATCHDOG {
            for c in 0..n {
                trial[c] = z[c] + step[c];
            }
            f(&trial, &mut rp);
            let new = norm(&rp);
            if new.is_finite() {
                z.copy_from_slice(&trial);
                r.copy_from_slice(&rp);
                res = new;
                relaxed += 1;
                if res < (1.0 - 1e-4) * res_ref {
                    (z_ref, r_ref, res_ref) = (z.to_vec(), r.clone(), res);
                    relaxed = 0;
                }
                continue;
            }
        }
        let mut lambda = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            for c in 0..n {
                trial[c] = z[c] + lambda * step[c];
            }
            f(&trial, &mut rp);
            let new = norm(&rp);
            if new.is_finite() && new < res {
                z.copy_from_slice(&trial);
                r.copy_from_slice(&rp);
                res = new;
                accepted = true;
                break;
            }
            lambda *= 0.5;
        }
        if !accepted {
            break;
        }
        (z_ref, r_ref, res_ref) = (z.to_vec(), r.clone(), res);
        relaxed = 0;
    }
    if res_ref < res {
        z.copy_from_slice(&z_ref);
        res = res_ref;
    }
    if res <= tol(z, 1e-8) {
        return Ok(());
    }
    Err(format!(
        "the initialization did not converge (residual norm {res:e})"
    ))
}

/// Full Newton steps the watchdog allows without a decrease of `|f|`.
const WATCHDOG: usize = 4;

/// An LU factorization with partial pivoting of a row-major `n × n`
/// matrix, after scaling each row to a largest entry of 1 (equations in
/// different units: a conductance of 1e-5 beside an inductance's 1e3).
struct Lu {
    a: Vec<f64>,
    perm: Vec<usize>,
    row_scale: Vec<f64>,
    n: usize,
}

impl Lu {
    /// `None` when a row is zero or a pivot vanishes (relative to the
    /// largest entry of the scaled matrix).
    fn factor(a: &[f64], n: usize) -> Option<Lu> {
        let mut a = a.to_vec();
        let mut row_scale = vec![1.0; n];
        for (i, s) in row_scale.iter_mut().enumerate() {
            let m = a[i * n..(i + 1) * n]
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            if !(m > 0.0 && m.is_finite()) {
                return None;
            }
            *s = 1.0 / m;
            a[i * n..(i + 1) * n].iter_mut().for_each(|v| *v *= *s);
        }
        let mut perm: Vec<usize> = (0..n).collect();
        for k in 0..n {
            let p = (k..n)
                .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
                .unwrap_or(k);
            if a[p * n + k].abs() <= 1e-14 {
                return None;
            }
            if p != k {
                for c in 0..n {
                    a.swap(k * n + c, p * n + c);
                }
                perm.swap(k, p);
            }
            for i in k + 1..n {
                let f = a[i * n + k] / a[k * n + k];
                a[i * n + k] = f;
                if f != 0.0 {
                    for c in k + 1..n {
                        a[i * n + c] -= f * a[k * n + c];
                    }
                }
            }
        }
        Some(Lu {
            a,
            perm,
            row_scale,
            n,
        })
    }

    /// Solves `A x = b` in place.
    fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        let pb: Vec<f64> = self
            .perm
            .iter()
            .map(|&i| b[i] * self.row_scale[i])
            .collect();
        b.copy_from_slice(&pb);
        for i in 0..n {
            let row = &self.a[i * n..i * n + i];
            let s: f64 = row.iter().zip(&b[..i]).map(|(l, x)| l * x).sum();
            b[i] -= s;
        }
        for k in (0..n).rev() {
            let row = &self.a[k * n + k + 1..(k + 1) * n];
            let s: f64 = row.iter().zip(&b[k + 1..]).map(|(u, x)| u * x).sum();
            b[k] = (b[k] - s) / self.a[k * n + k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_with_pivoting() {
        // [0 2 1; 1 1 0; 2 0 3] x = [7, 3, 11] has x = [1, 2, 3].
        let a = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 2.0, 0.0, 3.0];
        let lu = Lu::factor(&a, 3).expect("regular");
        let mut b = [7.0, 3.0, 11.0];
        lu.solve(&mut b);
        for (x, want) in b.iter().zip([1.0, 2.0, 3.0]) {
            assert!((x - want).abs() < 1e-12, "{b:?}");
        }
        assert!(Lu::factor(&[1.0, 2.0, 2.0, 4.0], 2).is_none());
    }

    #[test]
    fn newton_takes_the_full_steps_of_a_bilinear_system() {
        // w = 100 and (w + 1) i = 50 from w = i = 0: the Jacobian at the
        // start has no w-i coupling and |f| grows along the first full step
        // (to 5000), which a decrease test alone refuses; Newton's second
        // step solves it.
        let mut z = [0.0, 0.0];
        newton(&mut z, &[], &[], &mut |z, out| {
            out[0] = z[0] - 100.0;
            out[1] = z[0] * z[1] + z[1] - 50.0;
        })
        .expect("converges");
        assert!(
            (z[0] - 100.0).abs() < 1e-8 && (z[1] - 50.0 / 101.0).abs() < 1e-8,
            "{z:?}"
        );
    }

    #[test]
    fn newton_retries_a_singular_start_from_the_guesses() {
        // z0 z1 = 2 and z0 = z1 from (0, 0), where the first row of the
        // Jacobian (z1, z0) is zero: singular without guesses; from the
        // guess z0 = 1, Newton converges to (√2, √2).
        let mut f = |z: &[f64], out: &mut [f64]| {
            out[0] = z[0] * z[1] - 2.0;
            out[1] = z[0] - z[1];
        };
        let mut z = [0.0, 0.0];
        let e = newton(&mut z, &[], &[], &mut f).expect_err("singular");
        assert!(e.contains("singular"), "{e}");
        let mut z = [0.0, 0.0];
        newton(&mut z, &[(0, 1.0)], &[], &mut f).expect("converges");
        let r = std::f64::consts::SQRT_2;
        assert!(
            (z[0] - r).abs() < 1e-12 && (z[1] - r).abs() < 1e-12,
            "{z:?}"
        );
    }

    #[test]
    fn newton_retries_a_zero_start_where_the_residual_is_not_finite() {
        // A tank: m = 2 (from the level) and U/m = 3 (from the
        // temperature), with m = U = 0 at the start, where U/m is 0/0.
        let mut z = [0.0, 0.0];
        let mut f = |z: &[f64], out: &mut [f64]| {
            out[0] = z[0] - 2.0;
            out[1] = z[1] / z[0] - 3.0;
        };
        assert!(newton(&mut z, &[], &[], &mut f).is_err());
        let mut z = [0.0, 0.0];
        newton(&mut z, &[(0, 1.0), (1, 1.0)], &[], &mut f).expect("converges");
        assert!(
            (z[0] - 2.0).abs() < 1e-8 && (z[1] - 6.0).abs() < 1e-8,
            "{z:?}"
        );
    }

    #[test]
    fn newton_steps_follow_start_values_under_a_default_nominal() {
        // The Heidler impulse's parameters (MSL LightningImpulse, m = 5,
        // T1 = 1e-5 s, T2 = 3.5e-4 s) from their start values, with the
        // default nominal 1: increments of 1e-7 absolute made the Jacobian
        // 2 % off for T10 = 6e-6 s and Newton stalled at a residual of
        // 0.389. The root (double-precision Newton, residual 1e-14):
        // T = 2.40321464e-5, eta = 0.940524071, T10 = 6.13763971e-6,
        // tau1 = 9.62713457e-6, tau2 = 4.70714406e-4.
        let (m, t1, t2) = (5, 10e-6, 350e-6);
        let g = |t: f64, tau1: f64, tau2: f64| {
            let a = (t / tau1).powi(m);
            a / (1.0 + a) * (-t / tau2).exp()
        };
        let mut f = |z: &[f64], out: &mut [f64]| {
            let (t, eta, t10, tau1, tau2) = (z[0], z[1], z[2], z[3], z[4]);
            out[0] = tau2 / t * f64::from(m) - 1.0 - (t / tau1).powi(m);
            out[1] = eta - g(t, tau1, tau2);
            out[2] = 0.1 * eta - g(t10, tau1, tau2);
            out[3] = 0.9 * eta - g(t10 + 0.8 * t1, tau1, tau2);
            out[4] = 0.5 * eta - g(t10 - 0.1 * t1 + t2, tau1, tau2);
        };
        let t0 = t1 * (f64::from(m) * t2 / t1).powf(1.0 / f64::from(m + 1));
        let mut z = [t0, 1.0, 0.1 * t0, t1, t2];
        newton(&mut z, &[], &[1.0; 5], &mut f).expect("converges");
        let root = [
            2.40321464e-5,
            0.940524071,
            6.13763971e-6,
            9.62713457e-6,
            4.70714406e-4,
        ];
        for (a, b) in z.iter().zip(root) {
            assert!((a - b).abs() <= 1e-8 * b, "{z:?}");
        }
    }
}
