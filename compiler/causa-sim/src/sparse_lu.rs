//! The implicit integrators' linear solver: a sparse LU (faer's, with a
//! COLAMD column ordering and partial row pivoting) behind diffsol's dense
//! matrix type.
//!
//! diffsol's BDF and SDIRK methods factor the iteration matrix `M - hγJ`
//! whenever the step size or the Jacobian changes; with the dense LU that is
//! O(n³) per factorization and, on a switched-capacitor filter of 284
//! unknowns, most of the run. Circuit and multibody Jacobians have a few
//! nonzeros per row, so the factorization here works on the sparsity
//! pattern instead, and keeps diffsol's dense storage (the Jacobian is
//! still assembled from the exact forward-mode AD directional derivatives,
//! column by column).
//!
//! The pattern is the union of every nonzero the iteration matrix has shown
//! so far: an entry that becomes nonzero later (a switch closing, a branch
//! of an `if` taken) grows it and redoes the symbolic analysis, so the
//! factorization never drops an entry. Small or dense systems use diffsol's
//! dense LU unchanged.
//!
//! A zero pivot (a singular iteration matrix) shows as a non-finite
//! solution, which [`SparseLu::solve_in_place`] reports as a solve failure,
//! like the dense LU does: diffsol then shrinks the step or fails with its
//! own message.

use diffsol::Context as _;
use diffsol::matrix::{Matrix as _, MatrixCommon as _};
use diffsol::{LaError, LaLinearOp, NalgebraContext, NalgebraLU, NalgebraMat, NalgebraVec};
use diffsol_la::linear_solver::LinearSolver;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};
use std::cell::RefCell;

/// Systems with fewer unknowns keep the dense LU: it is faster there, and
/// every small model's numbers stay exactly as they were.
pub const SPARSE_MIN_UNKNOWNS: usize = 60;

/// A pattern with more than this share of nonzeros goes dense.
const MAX_DENSITY: f64 = 0.2;

type T = f64;

/// The sparse factorization state: the pattern in compressed columns, the
/// symbolic analysis for it, and the numeric factors.
struct Sparse {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// `in_pattern[j * n + i]`: entry `(i, j)` is in the pattern.
    in_pattern: Vec<bool>,
    values: Vec<T>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, T>,
    factor_scratch: MemBuffer,
    solve_scratch: RefCell<MemBuffer>,
    /// The last numeric factorization succeeded.
    factored: bool,
}

enum State {
    Unset,
    /// Too small or too dense: diffsol's own LU.
    Dense(NalgebraLU<T>),
    /// The matrix storage diffsol assembles into, and (after the first
    /// linearisation) the sparse factors.
    Sparse {
        a: NalgebraMat<T>,
        lu: Option<Box<Sparse>>,
    },
}

/// See the module documentation.
pub struct SparseLu {
    state: State,
    /// Symbolic analyses done (pattern growths + 1): for the statistics.
    pub analyses: usize,
    pub factorizations: usize,
}
impl Drop for SparseLu {
    fn drop(&mut self) {
        if std::env::var("CAUSA_TRACE").is_ok_and(|v| v.contains("lu")) {
            eprintln!(
                "sparse lu: {} analyses, {} factorizations",
                self.analyses, self.factorizations
            );
        }
    }
}

impl Default for SparseLu {
    fn default() -> Self {
        SparseLu {
            state: State::Unset,
            analyses: 0,
            factorizations: 0,
        }
    }
}

fn fail(msg: &str) -> LaError {
    LaError::Other(msg.to_string())
}

impl Sparse {
    /// Analyse the pattern of `mask` (column-major `n × n`).
    fn analyse(n: usize, in_pattern: Vec<bool>) -> Option<Box<Sparse>> {
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for j in 0..n {
            for i in 0..n {
                if in_pattern[j * n + i] {
                    row_idx.push(i);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let pattern = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_lu(pattern, Default::default()).ok()?;
        let factor_scratch = MemBuffer::try_new(
            symbolic.factorize_numeric_lu_scratch::<T>(Par::Seq, Default::default()),
        )
        .ok()?;
        let solve_scratch = MemBuffer::try_new(
            symbolic
                .solve_in_place_scratch::<T>(1, Par::Seq)
                .or(symbolic.solve_transpose_in_place_scratch::<T>(1, Par::Seq)),
        )
        .ok()?;
        let nnz = row_idx.len();
        Some(Box::new(Sparse {
            col_ptr,
            row_idx,
            in_pattern,
            values: vec![0.0; nnz],
            symbolic,
            numeric: NumericLu::new(),
            factor_scratch,
            solve_scratch: RefCell::new(solve_scratch),
            factored: false,
        }))
    }

    /// Gather the dense matrix's pattern entries and factor them.
    fn factor(&mut self, n: usize, dense: &[T]) {
        for j in 0..n {
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                self.values[k] = dense[j * n + self.row_idx[k]];
            }
        }
        let pattern =
            SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let a = SparseColMatRef::new(pattern, &self.values);
        self.factored = self
            .symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                a,
                Par::Seq,
                MemStack::new(&mut self.factor_scratch),
                Default::default(),
            )
            .is_ok();
    }

    fn solve(&self, x: &mut [T], transpose: bool) -> Result<(), LaError> {
        if !self.factored {
            return Err(fail("sparse LU: the iteration matrix is singular"));
        }
        let n = x.len();
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let mut scratch = self.solve_scratch.borrow_mut();
        let stack = MemStack::new(&mut scratch);
        let rhs = MatMut::from_column_major_slice_mut(x, n, 1);
        if transpose {
            lu.solve_transpose_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
        } else {
            lu.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
        }
        if x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(fail(
                "sparse LU: the iteration matrix is singular (zero pivot)",
            ))
        }
    }
}

impl SparseLu {
    /// The system uses the sparse factorization (for tests and statistics).
    pub fn is_sparse(&self) -> bool {
        matches!(self.state, State::Sparse { .. })
    }

    fn solve_impl(&self, b: &mut NalgebraVec<T>, transpose: bool) -> Result<(), LaError> {
        match &self.state {
            State::Unset => Err(fail("sparse LU: not initialised")),
            State::Dense(lu) => {
                if transpose {
                    lu.solve_transpose_in_place(b)
                } else {
                    lu.solve_in_place(b)
                }
            }
            State::Sparse { lu: None, .. } => Err(fail("sparse LU: not factored")),
            State::Sparse { lu: Some(lu), .. } => lu.solve(b.batch_as_mut_slice(0), transpose),
        }
    }
}

impl LinearSolver<NalgebraMat<T>> for SparseLu {
    fn set_linearisation<
        C: LaLinearOp<V = NalgebraVec<T>, T = T, M = NalgebraMat<T>, C = NalgebraContext>,
    >(
        &mut self,
        op: &C,
    ) {
        let (a, slot) = match &mut self.state {
            State::Unset => panic!("sparse LU: set_sparsity was not called"),
            State::Dense(lu) => {
                lu.set_linearisation(op);
                return;
            }
            State::Sparse { a, lu } => (a, lu),
        };
        op.matrix_inplace(a);
        let n = a.nrows();
        let dense = a.inner().as_slice();
        // Grow the pattern by every entry that is nonzero now (NaN too: it
        // must reach the solution) and is not in it yet.
        let grown = match slot {
            None => true,
            Some(lu) => dense
                .iter()
                .zip(&lu.in_pattern)
                .any(|(v, &inp)| !inp && *v != 0.0),
        };
        if grown {
            let mut in_pattern = match slot.take() {
                Some(lu) => lu.in_pattern,
                None => vec![false; n * n],
            };
            for (m, v) in in_pattern.iter_mut().zip(dense) {
                *m |= *v != 0.0;
            }
            // The diagonal always: a pivot there is the common case.
            for i in 0..n {
                in_pattern[i * n + i] = true;
            }
            let nnz = in_pattern.iter().filter(|&&m| m).count();
            if nnz as f64 > MAX_DENSITY * (n * n) as f64 {
                let mut dense_lu = NalgebraLU::default();
                dense_lu.set_sparsity(op);
                dense_lu.set_linearisation(op);
                self.state = State::Dense(dense_lu);
                return;
            }
            self.analyses += 1;
            if std::env::var("CAUSA_TRACE").is_ok_and(|v| v.contains("lu")) {
                eprintln!("sparse lu: n={n} nnz={nnz}");
            }
            *slot = Sparse::analyse(n, in_pattern);
            if slot.is_none() {
                // faer could not analyse the pattern (out of memory): the
                // dense LU still can.
                let mut dense_lu = NalgebraLU::default();
                dense_lu.set_sparsity(op);
                dense_lu.set_linearisation(op);
                self.state = State::Dense(dense_lu);
                return;
            }
        }
        if let Some(lu) = slot {
            lu.factor(n, dense);
        }
        self.factorizations += 1;
    }

    fn set_sparsity<
        C: LaLinearOp<V = NalgebraVec<T>, T = T, M = NalgebraMat<T>, C = NalgebraContext>,
    >(
        &mut self,
        op: &C,
    ) {
        let n = op.nrows();
        if n < SPARSE_MIN_UNKNOWNS || n != op.ncols() || op.context().nbatch() != 1 {
            let mut lu = NalgebraLU::default();
            lu.set_sparsity(op);
            self.state = State::Dense(lu);
        } else {
            let a = NalgebraMat::new_from_sparsity(n, n, None, *op.context());
            self.state = State::Sparse { a, lu: None };
        }
    }

    fn solve_in_place(&self, b: &mut NalgebraVec<T>) -> Result<(), LaError> {
        self.solve_impl(b, false)
    }

    fn solve_transpose_in_place(&self, b: &mut NalgebraVec<T>) -> Result<(), LaError> {
        self.solve_impl(b, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use diffsol::matrix::DenseMatrix as _;
    use diffsol::vector::Vector as _;

    /// A matrix given by its entries, as diffsol's linear solvers see it.
    struct Op {
        n: usize,
        entries: Vec<(usize, usize, f64)>,
        ctx: NalgebraContext,
    }

    impl LaLinearOp for Op {
        type T = f64;
        type V = NalgebraVec<f64>;
        type M = NalgebraMat<f64>;
        type C = NalgebraContext;
        fn nrows(&self) -> usize {
            self.n
        }
        fn ncols(&self) -> usize {
            self.n
        }
        fn context(&self) -> &NalgebraContext {
            &self.ctx
        }
        fn matrix_inplace(&self, y: &mut NalgebraMat<f64>) {
            for j in 0..self.n {
                for i in 0..self.n {
                    y.set_index(i, j, 0.0);
                }
            }
            for &(i, j, v) in &self.entries {
                y.set_index(i, j, y.get_index(i, j) + v);
            }
        }
    }

    /// A chain (tridiagonal) with a few long-range couplings, like a circuit.
    fn circuit(n: usize, extra: &[(usize, usize, f64)]) -> Op {
        let mut entries = Vec::new();
        for i in 0..n {
            entries.push((i, i, 4.0 + i as f64 * 0.01));
            if i + 1 < n {
                entries.push((i, i + 1, -1.0));
                entries.push((i + 1, i, -1.5));
            }
        }
        entries.push((0, n - 1, 0.5));
        entries.push((n / 2, 3, 2.0));
        entries.extend_from_slice(extra);
        Op {
            n,
            entries,
            ctx: NalgebraContext::default(),
        }
    }

    fn solve_both(op: &Op, lu: &mut SparseLu) -> (Vec<f64>, Vec<f64>) {
        let n = op.n;
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 1.0).collect();
        lu.set_linearisation(op);
        let mut x = NalgebraVec::from_slice(&b, op.ctx);
        lu.solve_in_place(&mut x).expect("sparse solve");
        let mut dense = NalgebraLU::<f64>::default();
        dense.set_sparsity(op);
        dense.set_linearisation(op);
        let mut y = NalgebraVec::from_slice(&b, op.ctx);
        dense.solve_in_place(&mut y).expect("dense solve");
        (x.clone_as_vec(), y.clone_as_vec())
    }

    fn assert_close(a: &[f64], b: &[f64]) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }

    #[test]
    fn sparse_solution_equals_the_dense_one() {
        let op = circuit(120, &[]);
        let mut lu = SparseLu::default();
        lu.set_sparsity(&op);
        assert!(lu.is_sparse());
        let (x, y) = solve_both(&op, &mut lu);
        assert_close(&x, &y);
        // The transpose too.
        let b: Vec<f64> = (0..op.n).map(|i| i as f64).collect();
        let mut xt = NalgebraVec::from_slice(&b, op.ctx);
        lu.solve_transpose_in_place(&mut xt).unwrap();
        let mut dense = NalgebraLU::<f64>::default();
        dense.set_sparsity(&op);
        dense.set_linearisation(&op);
        let mut yt = NalgebraVec::from_slice(&b, op.ctx);
        dense.solve_transpose_in_place(&mut yt).unwrap();
        assert_close(&xt.clone_as_vec(), &yt.clone_as_vec());
    }

    #[test]
    fn an_entry_that_appears_later_grows_the_pattern() {
        let mut lu = SparseLu::default();
        let op = circuit(100, &[]);
        lu.set_sparsity(&op);
        let (x, y) = solve_both(&op, &mut lu);
        assert_close(&x, &y);
        assert_eq!(lu.analyses, 1);
        // A switch closes: a coupling that was zero is not any more.
        let op = circuit(100, &[(10, 90, 3.0), (90, 10, -2.0)]);
        let (x, y) = solve_both(&op, &mut lu);
        assert_close(&x, &y);
        assert_eq!(lu.analyses, 2);
        // Same pattern again: no new analysis.
        let (x, y) = solve_both(&op, &mut lu);
        assert_close(&x, &y);
        assert_eq!(lu.analyses, 2);
    }

    #[test]
    fn a_pivot_off_the_diagonal_is_taken() {
        // Row 5's diagonal is zero; the permutation must find another pivot.
        let mut op = circuit(80, &[]);
        op.entries.retain(|&(i, j, _)| !(i == 5 && j == 5));
        let mut lu = SparseLu::default();
        lu.set_sparsity(&op);
        let (x, y) = solve_both(&op, &mut lu);
        assert_close(&x, &y);
    }

    #[test]
    fn a_singular_matrix_fails_the_solve() {
        // Column 7 is all zero.
        let mut op = circuit(90, &[]);
        op.entries.retain(|&(_, j, _)| j != 7);
        let mut lu = SparseLu::default();
        lu.set_sparsity(&op);
        lu.set_linearisation(&op);
        let mut x = NalgebraVec::from_slice(&vec![1.0; op.n], op.ctx);
        assert!(lu.solve_in_place(&mut x).is_err());
    }

    #[test]
    fn small_systems_use_the_dense_lu() {
        let op = circuit(20, &[]);
        let mut lu = SparseLu::default();
        lu.set_sparsity(&op);
        assert!(!lu.is_sparse());
        let (x, y) = solve_both(&op, &mut lu);
        assert_eq!(x, y);
    }
}
