//! The Newton homotopy, the fallback of the damped Newton of the
//! algebraic equations when the solution it starts from has no
//! continuation (a fold: the branch of solutions ends, as the output
//! branch of an op-amp's `noEvent` limiter with positive feedback ends
//! where the input crosses the hysteresis threshold). Damped Newton then
//! cycles between the fold and the unstable branch, or stalls at the
//! local minimum of `|f|` the fold leaves.
//!
//! The homotopy `H(z, η) = f(z) - η e`, `e = f(z0) / |f(z0)|`, is zero
//! at `(z0, |f(z0)|)` and at every root of `f` with `η = 0`: its zero set
//! through the start is the path of the Newton homotopy `f(z) - (1 - λ)
//! f(z0)` (`η = (1 - λ) |f(z0)|`, the residual's size along it, so a start
//! whose residual is small does not stretch the path in `λ`). It reaches a
//! root when bounded (Allgower and Georg, *Introduction to Numerical
//! Continuation Methods*, ch. 11); it is a whole curve through the start,
//! tracked in the direction of decreasing `η` and, when that end is
//! unbounded, in the other. It is tracked by arclength, so it passes the
//! turning points in `η` a fold makes (it climbs back through the unstable
//! branch to the other stable one): an Euler predictor along the tangent
//! and a Moore-Penrose (Gauss-Newton) corrector, which projects on the
//! path; at a corner of a piecewise `f` (the limiter's) the corner is
//! found by bisection on the tangent's change and the prediction follows
//! the next piece. The tangent's orientation keeps the sign of the
//! determinant of the augmented Jacobian `[H_z H_η; τᵀ]`, constant along
//! the path also where it turns by more than a right angle at a corner.

/// Solves `a x = b` (dense, row-major, partial pivoting): the solution
/// and the sign of `det a`; `None` if singular or not finite (a NaN
/// entry, which the elimination carries into the solution).
fn lu_det(a: Vec<f64>, b: Vec<f64>, n: usize) -> Option<(Vec<f64>, f64)> {
    crate::algebraic::lu_solve_signed(a, b, n).filter(|(x, _)| x.iter().all(|v| v.is_finite()))
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// `f` and its Jacobian (row-major, `n × n`) at a point: `false` when a
/// value is not finite.
pub type Eval<'a> = dyn FnMut(&[f64], &mut [f64], &mut [f64]) -> bool + 'a;

/// A root of `f` on the homotopy's path from `z0` (a start for Newton's
/// method on `f`, which polishes it), or `None` when the path is lost in
/// both directions (a singular augmented Jacobian, steps below the
/// smallest, an unbounded path, or the step budget spent).
pub fn track(z0: &[f64], eval: &mut Eval<'_>) -> Option<Vec<f64>> {
    let n = z0.len();
    let mut f0 = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    if !eval(z0, &mut f0, &mut jac) {
        return None;
    }
    let size = norm(&f0);
    if size == 0.0 {
        return Some(z0.to_vec());
    }
    let e: Vec<f64> = f0.iter().map(|v| v / size).collect();
    track_one(z0, size, &e, -1.0, eval).or_else(|| track_one(z0, size, &e, 1.0, eval))
}

/// [`track`] in one direction: `sense` the sign of the start tangent's
/// `η` component.
fn track_one(
    z0: &[f64],
    size: f64,
    e: &[f64],
    sense: f64,
    eval: &mut Eval<'_>,
) -> Option<Vec<f64>> {
    let n = z0.len();
    let m = n + 1;
    // Scaled coordinates: z = z0 + s ξ, the arclength in units of each
    // unknown's size (1 where it is small); η in the residual's units.
    let s: Vec<f64> = z0.iter().map(|v| 1.0 + v.abs()).collect();
    let point = |y: &[f64]| -> Vec<f64> { (0..n).map(|i| z0[i] + s[i] * y[i]).collect() };
    let mut jac = vec![0.0; n * n];
    let mut r = vec![0.0; n];
    if !eval(z0, &mut r, &mut jac) {
        return None;
    }
    // The augmented Jacobian `A = [H_ξ, H_η] = [J diag(s), -e]` (n × m).
    let augmented = |jac: &[f64]| -> Vec<f64> {
        let mut a = vec![0.0; n * m];
        for i in 0..n {
            for j in 0..n {
                a[i * m + j] = jac[i * n + j] * s[j];
            }
            a[i * m + n] = -e[i];
        }
        a
    };
    // The unit tangent in the null space of `a`, from the bordered system
    // `[a; cᵀ] τ = e_m`, and the sign of `det [a; τᵀ]`, which is that of
    // `det [a; cᵀ]` (the matrix determinant lemma, `c·τ = 1`).
    let tangent = |a: &[f64], c: &[f64]| -> Option<(Vec<f64>, f64)> {
        let mut b = a.to_vec();
        b.extend_from_slice(c);
        let mut unit = vec![0.0; m];
        unit[m - 1] = 1.0;
        let (t, det) = lu_det(b, unit, m)?;
        let l = norm(&t);
        Some((t.iter().map(|v| v / l).collect(), det))
    };
    let mut y = vec![0.0; m];
    y[n] = size;
    let mut c = vec![0.0; m];
    c[n] = 1.0;
    let (mut tau, det) = tangent(&augmented(&jac), &c)?;
    let orientation = det * sense;
    tau.iter_mut().for_each(|v| *v *= sense);
    // The oriented tangent of the linearization at `y` (for a piecewise
    // `f`, of the piece `y` is in).
    let oriented =
        |eval: &mut Eval<'_>, y: &[f64], c: &[f64], jac: &mut Vec<f64>| -> Option<Vec<f64>> {
            let mut r = vec![0.0; n];
            if !eval(&point(y), &mut r, jac) {
                return None;
            }
            let (mut t, det) = tangent(&augmented(jac), c)?;
            if det != orientation {
                t.iter_mut().for_each(|v| *v = -*v);
            }
            Some(t)
        };
    // A corrected point `yc` of a step from `from` along `dir` follows the
    // path, not a jump to another part of it (the corrector's projection
    // from a prediction past a corner can land on a far piece of the same
    // curve, beyond a root): the midpoint of the chord projects on the
    // path within a quarter of the chord (an arc turning by 60 degrees
    // bows out by 0.13 of its chord), and the tangent there turns by at
    // most 60 degrees. With the tangent at `yc`.
    let accept = |eval: &mut Eval<'_>,
                  from: &[f64],
                  dir: &[f64],
                  yc: Vec<f64>,
                  it: usize|
     -> Option<(Vec<f64>, usize, Vec<f64>)> {
        let chord = (0..m)
            .map(|k| (yc[k] - from[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        let mid: Vec<f64> = (0..m).map(|k| 0.5 * (from[k] + yc[k])).collect();
        let (p, _) = correct(&mid, chord, &mut *eval, &point, &augmented, e)?;
        if (0..m).map(|k| (p[k] - mid[k]).powi(2)).sum::<f64>().sqrt() > 0.25 * chord {
            return None;
        }
        let mut jac = vec![0.0; n * n];
        let next = oriented(&mut *eval, &yc, dir, &mut jac)?;
        (dot(&next, dir) >= 0.5).then_some((yc, it, next))
    };
    let bound = 1e4 * (1.0 + size);
    let mut ds = 0.1;
    let (ds_min, ds_max) = (1e-9, 1e3);
    for _ in 0..2000 {
        if ds < ds_min {
            return None;
        }
        let pred: Vec<f64> = (0..m).map(|k| y[k] + ds * tau[k]).collect();
        let mut step = correct(&pred, ds, &mut *eval, &point, &augmented, e)
            .and_then(|(yc, it)| accept(&mut *eval, &y, &tau, yc, it));
        // Where the step's path starts: `y`, or the corner it turned at.
        let mut from = y.clone();
        if step.is_none() {
            // A corner of a piecewise `f` within the step: the tangent of
            // the piece at the prediction differs from the path's. The
            // corner by bisection on the tangent's change along the step
            // (the path follows the old piece's line up to it), then the
            // prediction along the next piece's tangent from the corner.
            let beyond = oriented(&mut *eval, &pred, &tau, &mut jac);
            if let Some(out) = beyond.filter(|t| dot(t, &tau) < 1.0 - 1e-6) {
                let (mut lo, mut hi) = (0.0, ds);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    let at: Vec<f64> = (0..m).map(|k| y[k] + mid * tau[k]).collect();
                    match oriented(&mut *eval, &at, &tau, &mut jac) {
                        Some(t) if dot(&t, &tau) >= 1.0 - 1e-9 => lo = mid,
                        _ => hi = mid,
                    }
                }
                let corner: Vec<f64> = (0..m).map(|k| y[k] + hi * tau[k]).collect();
                let out = oriented(&mut *eval, &corner, &tau, &mut jac)
                    .filter(|t| dot(t, &tau) < 1.0 - 1e-9)
                    .unwrap_or(out);
                let pred: Vec<f64> = (0..m).map(|k| corner[k] + ds * out[k]).collect();
                step = correct(&pred, ds, &mut *eval, &point, &augmented, e)
                    .and_then(|(yc, it)| accept(&mut *eval, &corner, &out, yc, it));
                from = corner;
            }
        }
        let Some((yc, iterations, next)) = step else {
            ds *= 0.5;
            continue;
        };
        // A crossing of η = 0 on the step's segments (to the corner, and
        // from it): the point on that chord.
        for (a, b) in [(&y, &from), (&from, &yc)] {
            if (a[n] > 0.0) != (b[n] > 0.0) || b[n] == 0.0 {
                let theta = a[n] / (a[n] - b[n]);
                let at: Vec<f64> = (0..m).map(|k| a[k] + theta * (b[k] - a[k])).collect();
                return Some(point(&at));
            }
        }
        if yc.iter().any(|v| v.abs() > bound) {
            return None;
        }
        y = yc;
        tau = next;
        if iterations <= 2 {
            ds = (2.0 * ds).min(ds_max);
        }
    }
    None
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The Moore-Penrose corrector from the prediction `pred` (a step `ds`
/// along the path): Gauss-Newton on `H = 0`, `Δ = -Aᵀ (A Aᵀ)⁻¹ H`, the
/// nearest point of the path. The point and the iterations it took, or
/// `None` when it does not converge within a distance `ds` of `pred`.
fn correct(
    pred: &[f64],
    ds: f64,
    eval: &mut Eval<'_>,
    point: &dyn Fn(&[f64]) -> Vec<f64>,
    augmented: &dyn Fn(&[f64]) -> Vec<f64>,
    e: &[f64],
) -> Option<(Vec<f64>, usize)> {
    let m = pred.len();
    let n = m - 1;
    let mut yc = pred.to_vec();
    let mut r = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    for it in 0..10 {
        if !eval(&point(&yc), &mut r, &mut jac) {
            return None;
        }
        let eta = yc[n];
        let h: Vec<f64> = (0..n).map(|i| r[i] - eta * e[i]).collect();
        let a = augmented(&jac);
        let mut aat = vec![0.0; n * n];
        for i in 0..n {
            for k in 0..n {
                aat[i * n + k] = (0..m).map(|j| a[i * m + j] * a[k * m + j]).sum();
            }
        }
        let (w, _) = lu_det(aat, h, n)?;
        let delta: Vec<f64> = (0..m)
            .map(|j| -(0..n).map(|i| a[i * m + j] * w[i]).sum::<f64>())
            .collect();
        for (v, d) in yc.iter_mut().zip(&delta) {
            *v += d;
        }
        if delta.iter().all(|d| d.abs() <= 1e-10 * ds.max(1e-3)) {
            let far = (0..m)
                .map(|k| (yc[k] - pred[k]).powi(2))
                .sum::<f64>()
                .sqrt()
                > ds;
            return (!far).then_some((yc, it));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::track;

    /// The Schmitt trigger's node equation, `vin - v (1 + k) + k lim(V0 v)`
    /// with `lim` the op-amp's output limited to ±15 V, `k = 1/15`, `V0 =
    /// 15000`: for `|vin| < 0.9989` three roots (the two saturated ones
    /// and the unstable linear one), at `vin = -1.2` only the low one.
    fn schmitt(vin: f64) -> impl FnMut(&[f64], &mut [f64], &mut [f64]) -> bool {
        move |z: &[f64], r: &mut [f64], j: &mut [f64]| {
            let k = 1.0 / 15.0;
            let a = 15000.0 * z[0];
            let (lim, slope) = if a > 15.0 {
                (15.0, 0.0)
            } else if a < -15.0 {
                (-15.0, 0.0)
            } else {
                (a, 15000.0)
            };
            r[0] = vin - z[0] * (1.0 + k) + k * lim;
            j[0] = -(1.0 + k) + k * slope;
            true
        }
    }

    #[test]
    fn the_path_passes_the_fold_and_its_corners_to_the_other_branch() {
        // From the high branch at vin = -0.9 (v = 0.09375), now at
        // vin = -1.2, past the fold at -0.9989: the high branch is gone.
        let z0 = [(-0.9 + 1.0) * 15.0 / 16.0];
        let z = track(&z0, &mut schmitt(-1.2)).expect("a path to a root");
        let low = (-1.2 - 1.0) * 15.0 / 16.0;
        assert!((z[0] - low).abs() <= 1e-6, "{z:?} vs {low}");
    }

    #[test]
    fn a_path_of_a_function_without_roots_is_lost() {
        // f = z^2 + 1: the path from 0.5 turns at z = 0 and leaves.
        let mut f = |z: &[f64], r: &mut [f64], j: &mut [f64]| {
            r[0] = z[0] * z[0] + 1.0;
            j[0] = 2.0 * z[0];
            true
        };
        assert_eq!(track(&[0.5], &mut f), None);
    }

    #[test]
    fn a_two_dimensional_fold() {
        // The Schmitt trigger with the node voltage v and the feedback
        // current i as unknowns: (vin - v)/R1 = i, i R2 = v - lim(V0 v).
        let mut f = |z: &[f64], r: &mut [f64], j: &mut [f64]| {
            let (v, i) = (z[0], z[1]);
            let a = 15000.0 * v;
            let (lim, slope) = if a > 15.0 {
                (15.0, 0.0)
            } else if a < -15.0 {
                (-15.0, 0.0)
            } else {
                (a, 15000.0)
            };
            r[0] = (-1.2 - v) / 1000.0 - i;
            r[1] = i * 15000.0 - (v - lim);
            j.copy_from_slice(&[-1e-3, -1.0, -(1.0 - slope), 15000.0]);
            true
        };
        let v0 = (-0.9 + 1.0) * 15.0 / 16.0;
        let z0 = [v0, (-0.9 - v0) / 1000.0];
        let z = track(&z0, &mut f).expect("a path to a root");
        let low = (-1.2 - 1.0) * 15.0 / 16.0;
        assert!((z[0] - low).abs() <= 1e-6, "{z:?} vs {low}");
    }

    #[test]
    fn a_path_unbounded_one_way_is_tracked_the_other() {
        // The inverting Schmitt trigger, u = lim(V0 (u/16 - vin)) in the
        // output u: from u = 15 just past the threshold (vin = 0.937, the
        // high branch ends at 15/16 - 1e-3 = 0.9365), the path towards a smaller
        // residual climbs over the upper corner and leaves along u -> +inf;
        // the other way it passes the lower corner to the root u = -15.
        let mut f = |z: &[f64], r: &mut [f64], j: &mut [f64]| {
            let a = 15000.0 * (z[0] / 16.0 - 0.937);
            let (lim, slope) = if a > 15.0 {
                (15.0, 0.0)
            } else if a < -15.0 {
                (-15.0, 0.0)
            } else {
                (a, 15000.0 / 16.0)
            };
            r[0] = lim - z[0];
            j[0] = slope - 1.0;
            true
        };
        let z = track(&[15.0], &mut f).expect("a path to a root");
        assert!((z[0] + 15.0).abs() <= 1e-6, "{z:?}");
    }
}
