//! The LAPACK routines MSL examples call, on row-major Modelica matrices
//! (MLS 12.9.1.2 passes arrays to FORTRAN 77 transposed, so the Modelica
//! meaning is what is computed here): `dgesv`, LU with partial pivoting.

/// Solves `A X = B` for `n × n` `a` and `n × nrhs` `b` (both row-major);
/// returns `(X, LU, ipiv (1-based), info)` as LAPACK's `dgesv` does:
/// `info = i > 0` when `U[i, i]` is exactly zero (X is then `B`).
pub fn dgesv(n: usize, nrhs: usize, a: &[f64], b: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<i64>, i64) {
    let mut lu = a.to_vec();
    let mut x = b.to_vec();
    let mut ipiv = vec![0i64; n];
    let mut info = 0;
    for k in 0..n {
        let mut p = k;
        for i in k + 1..n {
            if lu[i * n + k].abs() > lu[p * n + k].abs() {
                p = i;
            }
        }
        ipiv[k] = p as i64 + 1;
        if lu[p * n + k] == 0.0 {
            if info == 0 {
                info = k as i64 + 1;
            }
            continue;
        }
        if p != k {
            for j in 0..n {
                lu.swap(k * n + j, p * n + j);
            }
            for j in 0..nrhs {
                x.swap(k * nrhs + j, p * nrhs + j);
            }
        }
        for i in k + 1..n {
            let f = lu[i * n + k] / lu[k * n + k];
            lu[i * n + k] = f;
            for j in k + 1..n {
                lu[i * n + j] -= f * lu[k * n + j];
            }
            for j in 0..nrhs {
                x[i * nrhs + j] -= f * x[k * nrhs + j];
            }
        }
    }
    if info != 0 {
        return (b.to_vec(), lu, ipiv, info);
    }
    for j in 0..nrhs {
        for i in (0..n).rev() {
            let mut s = x[i * nrhs + j];
            for k in i + 1..n {
                s -= lu[i * n + k] * x[k * nrhs + j];
            }
            x[i * nrhs + j] = s / lu[i * n + i];
        }
    }
    (x, lu, ipiv, info)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_with_pivoting() {
        // [0 1; 2 1] x = [1; 3] → x = [1, 1]; the first pivot swaps rows.
        let (x, _, ipiv, info) = dgesv(2, 1, &[0.0, 1.0, 2.0, 1.0], &[1.0, 3.0]);
        assert_eq!(info, 0);
        assert_eq!(x, vec![1.0, 1.0]);
        assert_eq!(ipiv, vec![2, 2]);
        // Two right-hand sides.
        let (x, _, _, _) = dgesv(2, 2, &[2.0, 0.0, 0.0, 4.0], &[2.0, 4.0, 8.0, 4.0]);
        assert_eq!(x, vec![1.0, 2.0, 2.0, 1.0]);
    }

    #[test]
    fn singular_matrices_report_info() {
        let (_, _, _, info) = dgesv(2, 1, &[1.0, 2.0, 2.0, 4.0], &[1.0, 1.0]);
        assert_eq!(info, 2);
    }
}
