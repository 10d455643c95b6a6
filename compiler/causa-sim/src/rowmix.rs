//! A constant row transformation `T` that brings a residual form
//! `M xdot = f(t, u)` (after index reduction a state derivative often
//! appears in several rows: `w = der(phi)` and `der(phi) = der(a) - der(b)`)
//! into the semi-explicit form `[I 0; 0 0] u' = T f(t, u)`: `nx` pivot rows
//! `P` with a regular block `M_P` become `xdot = M_P⁻¹ f_P`, and every other
//! row `i` that reads `xdot` becomes the algebraic row
//! `f_i - M_i M_P⁻¹ f_P = 0`. `T` is invertible, so the solutions are the
//! same, and the integrators' consistent initialization, which needs zero
//! rows and zero columns of `M` to match, applies.

use crate::SimError;

#[derive(Clone, Debug)]
pub struct RowMix {
    nx: usize,
    /// The pivot rows, one per state.
    pivots: Vec<usize>,
    /// `M_P⁻¹`, row-major `nx × nx`.
    minv: Vec<f64>,
    /// The non-pivot rows in order, each with its combination of pivot
    /// rows `(k, c)`: `f'_i = f_i - Σ c f_{P[k]}`.
    rest: Vec<(usize, Vec<(usize, f64)>)>,
}

impl RowMix {
    /// `None` when `M` already is `[I 0; 0 0]`. `names[j]` names state `j`
    /// for the error when `M` has no regular `nx × nx` block.
    pub fn new(
        n: usize,
        nx: usize,
        mass: &[(usize, usize, f64)],
        names: &[String],
    ) -> Result<Option<RowMix>, SimError> {
        if mass.len() == nx && mass.iter().all(|&(i, j, v)| i == j && v == 1.0) {
            return Ok(None);
        }
        // Dense rows of M for the rows that read xdot.
        let mut rows: Vec<usize> = mass.iter().map(|&(i, _, _)| i).collect();
        rows.sort_unstable();
        rows.dedup();
        let index = |r: usize| rows.binary_search(&r).ok();
        let mut a = vec![0.0; rows.len() * nx];
        for &(i, j, v) in mass {
            if let Some(k) = index(i) {
                a[k * nx + j] += v;
            }
        }
        let dense = a.clone();
        // Pivot rows by Gaussian elimination with partial pivoting.
        let mut used = vec![false; rows.len()];
        let mut pivots = Vec::with_capacity(nx);
        for j in 0..nx {
            let scale = (0..rows.len())
                .map(|k| a[k * nx + j].abs())
                .fold(0.0f64, f64::max);
            let best = (0..rows.len())
                .filter(|&k| !used[k])
                .max_by(|&p, &q| a[p * nx + j].abs().total_cmp(&a[q * nx + j].abs()));
            let Some(p) = best.filter(|&p| a[p * nx + j].abs() > 1e-12 * scale.max(1e-300)) else {
                return Err(SimError::new(format!(
                    "the state derivative der({}) is not determined by the residual form (its mass matrix column is dependent)",
                    names.get(j).map_or("?", String::as_str)
                )));
            };
            used[p] = true;
            pivots.push(p);
            let pv = a[p * nx + j];
            for k in 0..rows.len() {
                if !used[k] {
                    let f = a[k * nx + j] / pv;
                    if f != 0.0 {
                        for c in j..nx {
                            a[k * nx + c] -= f * a[p * nx + c];
                        }
                    }
                }
            }
        }
        // M_P and its inverse (Gauss-Jordan).
        let mut mp = vec![0.0; nx * nx];
        for (r, &p) in pivots.iter().enumerate() {
            mp[r * nx..(r + 1) * nx].copy_from_slice(&dense[p * nx..(p + 1) * nx]);
        }
        let minv = invert(&mut mp, nx).ok_or_else(|| {
            SimError::new("the residual form's mass matrix has no regular block for the states")
        })?;
        let pivot_rows: Vec<usize> = pivots.iter().map(|&k| rows[k]).collect();
        let mut rest = Vec::with_capacity(n - nx);
        for i in 0..n {
            if pivot_rows.contains(&i) {
                continue;
            }
            let mut comb = Vec::new();
            if let Some(k) = index(i) {
                // c = M_i M_P⁻¹
                let mi = &dense[k * nx..(k + 1) * nx];
                for c in 0..nx {
                    let v: f64 = (0..nx).map(|j| mi[j] * minv[j * nx + c]).sum();
                    if v != 0.0 {
                        comb.push((c, v));
                    }
                }
            }
            rest.push((i, comb));
        }
        Ok(Some(RowMix {
            nx,
            pivots: pivot_rows,
            minv,
            rest,
        }))
    }

    /// Bounds on the errors of `T f` from bounds `b` on those of `f`
    /// (first order: `|T| b`).
    pub fn apply_bound(&self, b: &[f64]) -> Vec<f64> {
        let nx = self.nx;
        let mut out = b.to_vec();
        for (j, o) in out.iter_mut().enumerate().take(nx) {
            *o = (0..nx)
                .map(|c| self.minv[j * nx + c].abs() * b[self.pivots[c]])
                .sum();
        }
        for (m, (i, comb)) in self.rest.iter().enumerate() {
            out[nx + m] = b[*i]
                + comb
                    .iter()
                    .map(|&(c, w)| w.abs() * b[self.pivots[c]])
                    .sum::<f64>();
        }
        out
    }

    /// `f ← T f`, with `buf` as scratch (same length as `f`).
    pub fn apply(&self, f: &mut [f64], buf: &mut Vec<f64>) {
        buf.clear();
        buf.extend_from_slice(f);
        let nx = self.nx;
        for (j, fj) in f.iter_mut().enumerate().take(nx) {
            let mut s = 0.0;
            for (c, &p) in self.pivots.iter().enumerate() {
                s += self.minv[j * nx + c] * buf[p];
            }
            *fj = s;
        }
        for (m, (i, comb)) in self.rest.iter().enumerate() {
            let mut v = buf[*i];
            for &(c, w) in comb {
                v -= w * buf[self.pivots[c]];
            }
            f[nx + m] = v;
        }
    }
}

/// The inverse of the `n × n` matrix `a` (destroyed), or `None` if singular.
pub(crate) fn invert(a: &mut [f64], n: usize) -> Option<Vec<f64>> {
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        inv[i * n + i] = 1.0;
    }
    for col in 0..n {
        let p = (col..n).max_by(|&r, &s| a[r * n + col].abs().total_cmp(&a[s * n + col].abs()))?;
        if a[p * n + col].abs() < 1e-300 {
            return None;
        }
        if p != col {
            for c in 0..n {
                a.swap(p * n + c, col * n + c);
                inv.swap(p * n + c, col * n + c);
            }
        }
        let pv = a[col * n + col];
        for c in 0..n {
            a[col * n + c] /= pv;
            inv[col * n + c] /= pv;
        }
        for r in 0..n {
            if r != col {
                let f = a[r * n + col];
                if f != 0.0 {
                    for c in 0..n {
                        a[r * n + c] -= f * a[col * n + c];
                        inv[r * n + c] -= f * inv[col * n + c];
                    }
                }
            }
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_rows_reading_one_derivative_become_one_differential_row() {
        // Rows: 0: xdot - y0 = 0 (f0 = y0), 1: 2 xdot - y1 = 0, 2: y0 - 1 = 0.
        let mass = vec![(0, 0, 1.0), (1, 0, 2.0)];
        let mix = RowMix::new(3, 1, &mass, &["x".into()])
            .expect("regular")
            .expect("a transformation");
        let mut f = vec![5.0, 8.0, 0.5];
        let mut buf = Vec::new();
        mix.apply(&mut f, &mut buf);
        // The pivot is row 1 (|2| > |1|): xdot = 8 / 2 = 4; row 0 becomes
        // 5 - (1/2) 8 = 1; row 2 is unchanged.
        assert_eq!(f, vec![4.0, 1.0, 0.5]);
    }

    #[test]
    fn semi_explicit_mass_needs_no_transformation() {
        let mass = vec![(0, 0, 1.0), (1, 1, 1.0)];
        assert!(RowMix::new(3, 2, &mass, &[]).expect("ok").is_none());
    }

    #[test]
    fn dependent_columns_are_an_error_naming_the_state() {
        let mass = vec![(0, 0, 1.0), (0, 1, 1.0), (1, 0, 2.0), (1, 1, 2.0)];
        let e = RowMix::new(3, 2, &mass, &["a".into(), "b".into()]).unwrap_err();
        assert!(e.message.contains("der(b)"), "{}", e.message);
    }
}
