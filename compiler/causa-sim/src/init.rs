//! The initialization solve (MLS 8.6): the initial equations that start
//! values do not settle form `r(x_free) = 0`, read with the algebraics and
//! state derivatives that the model computes from `x`. Damped Newton
//! (halving the step until `|r|` decreases, at most 30 halvings) with a
//! forward-difference Jacobian and a dense LU with partial pivoting.
//!
//! In the residual form the unknowns also include the algebraics and the
//! state derivatives, and the rows include the residual equations.
//!
//! The Jacobian is by finite differences because `r` composes three
//! programs (right-hand side, algebraics, initial residuals); the AD
//! programs differentiate one program at a time.

use crate::SimError;
use crate::system::{Form, System};
use causa_ir::solve::Model;

/// Solves the initialization system of `model` in place in `u`. In the
/// ODE form the unknowns are the free states; in the residual form they
/// are the free states, the algebraics and the state derivatives, and the
/// residual equations join the initial equations.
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
    match sys.form {
        Form::Ode => {
            let mut z: Vec<f64> = free.iter().map(|&i| u[i]).collect();
            let mut work = u.to_vec();
            newton(&mut z, &mut |z: &[f64], out: &mut [f64]| {
                for (c, &i) in free.iter().enumerate() {
                    work[i] = z[c];
                }
                sys.initial_residuals(t0, &work, out);
            })
            .map_err(fail)?;
            for (c, &i) in free.iter().enumerate() {
                u[i] = z[c];
            }
        }
        Form::Dae => {
            let (nx, ny, nf) = (sys.nx, sys.nr, free.len());
            // z = [x_free; y; xdot]
            let mut z: Vec<f64> = free.iter().map(|&i| u[i]).collect();
            z.extend_from_slice(&u[nx..nx + ny]);
            z.extend(std::iter::repeat_n(0.0, nx));
            let mut x = u[..nx].to_vec();
            newton(&mut z, &mut |z: &[f64], out: &mut [f64]| {
                for (c, &i) in free.iter().enumerate() {
                    x[i] = z[c];
                }
                let (y, xdot) = z[nf..].split_at(ny);
                let (f, r) = out.split_at_mut(nx + ny);
                sys.residual_with(t0, &x, xdot, y, f);
                sys.initial_residuals_with(t0, &x, xdot, y, r);
            })
            .map_err(fail)?;
            for (c, &i) in free.iter().enumerate() {
                u[i] = z[c];
            }
            u[nx..nx + ny].copy_from_slice(&z[nf..nf + ny]);
        }
    }
    Ok(())
}

/// Damped Newton on `f(z) = 0` (`f` has as many rows as `z`).
fn newton(z: &mut [f64], f: &mut dyn FnMut(&[f64], &mut [f64])) -> Result<(), String> {
    let n = z.len();
    let norm = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>().sqrt();
    let tol = |z: &[f64], k: f64| k * (1.0 + z.iter().map(|v| v.abs()).fold(0.0, f64::max));
    let mut r = vec![0.0; n];
    f(z, &mut r);
    let mut res = norm(&r);
    let mut jac = vec![0.0; n * n];
    let mut rp = vec![0.0; n];
    let mut trial = z.to_vec();
    for _ in 0..100 {
        if res <= tol(z, 1e-10) {
            return Ok(());
        }
        if !res.is_finite() {
            return Err("the initial equations evaluate to a non-finite value".into());
        }
        for c in 0..n {
            let h = 1e-7 * (1.0 + z[c].abs());
            trial.copy_from_slice(z);
            trial[c] += h;
            f(&trial, &mut rp);
            for k in 0..n {
                jac[k * n + c] = (rp[k] - r[k]) / h;
            }
        }
        let mut step: Vec<f64> = r.iter().map(|v| -v).collect();
        if !lu_solve(&mut jac, &mut step, n) {
            return Err(
                "the initialization system is singular: the initial equations do not determine the free states".into(),
            );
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
    }
    if res <= tol(z, 1e-8) {
        return Ok(());
    }
    Err(format!(
        "the initialization did not converge (residual norm {res:e})"
    ))
}

/// Solves `a x = b` in place (`a` row-major `n × n`, overwritten); `false`
/// when a pivot vanishes.
fn lu_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        if a[p * n + k].abs() <= 1e-14 * scale {
            return false;
        }
        if p != k {
            for c in 0..n {
                a.swap(k * n + c, p * n + c);
            }
            b.swap(k, p);
        }
        for i in k + 1..n {
            let f = a[i * n + k] / a[k * n + k];
            if f != 0.0 {
                for c in k..n {
                    a[i * n + c] -= f * a[k * n + c];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut s = b[k];
        for c in k + 1..n {
            s -= a[k * n + c] * b[c];
        }
        b[k] = s / a[k * n + k];
    }
    true
}
