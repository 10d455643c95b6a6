//! The interpreter of compiled Modelica functions: values against closed
//! forms, partials (dual numbers) against central finite differences, and
//! the guards (asserts, the loop limit).

use causa_ir::solve::{BinaryOp, CmpOp, FnExpr, FnStmt, Function, UnaryOp};
use causa_sim::fninterp::{self, Compiled};
use causa_sim::functions::NativeFn;
use std::sync::Arc;

fn v(k: u32) -> FnExpr {
    FnExpr::Var(k)
}
fn c(x: f64) -> FnExpr {
    FnExpr::Const(x)
}
fn bin(op: BinaryOp, a: FnExpr, b: FnExpr) -> FnExpr {
    FnExpr::Binary(op, Box::new(a), Box::new(b))
}
fn cmp(op: CmpOp, a: FnExpr, b: FnExpr) -> FnExpr {
    FnExpr::Compare(op, Box::new(a), Box::new(b))
}
fn set(var: u32, value: FnExpr) -> FnStmt {
    FnStmt::Assign { var, value }
}

fn no_callees(name: &str, _: usize) -> Result<NativeFn, String> {
    Err(format!("unknown function `{name}`"))
}

fn compile(f: Function) -> Arc<Compiled> {
    let name = f.name.clone();
    fninterp::compile(&[f], &name, &no_callees).unwrap()
}

/// `y = cbrt(a)` by Newton's method from `y = a` (a >= 1), `y2 = y * y`:
/// v0 = a, v1 = y, v2 = y2, v3 = dy.
fn cbrt() -> Function {
    let step = bin(
        BinaryOp::Div,
        bin(BinaryOp::Sub, FnExpr::PowI(Box::new(v(1)), 3), v(0)),
        bin(BinaryOp::Mul, c(3.0), FnExpr::PowI(Box::new(v(1)), 2)),
    );
    Function {
        name: "cbrt".into(),
        n_inputs: 1,
        n_vars: 4,
        outputs: vec![1, 2],
        body: vec![
            set(1, v(0)),
            set(3, c(1.0)),
            FnStmt::While {
                condition: cmp(
                    CmpOp::Gt,
                    FnExpr::Unary(UnaryOp::Abs, Box::new(v(3))),
                    bin(BinaryOp::Mul, c(1e-15), v(1)),
                ),
                body: vec![set(3, step), set(1, bin(BinaryOp::Sub, v(1), v(3)))],
            },
            set(2, bin(BinaryOp::Mul, v(1), v(1))),
        ],
        span: None,
        impure: false,
    }
}

/// `s = sum(w[i] * x^i for i in 1:n)` with `n = floor(u)` at run time, and
/// an early return with `s = -1` for `u < 0`: v0 = x, v1 = u, v2 = s, v3 = i.
fn power_sum() -> Function {
    Function {
        name: "powerSum".into(),
        n_inputs: 2,
        n_vars: 4,
        outputs: vec![2],
        body: vec![
            FnStmt::If {
                branches: vec![(
                    cmp(CmpOp::Lt, v(1), c(0.0)),
                    vec![set(2, c(-1.0)), FnStmt::Return],
                )],
                else_body: vec![],
            },
            set(2, c(0.0)),
            FnStmt::For {
                var: 3,
                start: c(1.0),
                step: c(1.0),
                stop: FnExpr::Unary(UnaryOp::Floor, Box::new(v(1))),
                body: vec![set(
                    2,
                    bin(
                        BinaryOp::Add,
                        v(2),
                        bin(BinaryOp::Mul, v(3), bin(BinaryOp::Pow, v(0), v(3))),
                    ),
                )],
            },
        ],
        span: None,
        impure: false,
    }
}

fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol * (1.0 + b.abs()), "{what}: {a} vs {b}");
}

/// Central differences of output `k` with respect to argument `j`.
fn fd(f: &Compiled, args: &[f64], k: usize, j: usize) -> f64 {
    let h = 1e-6 * (1.0 + args[j].abs());
    let mut p = args.to_vec();
    let mut m = args.to_vec();
    p[j] += h;
    m[j] -= h;
    (f.values(&p).unwrap()[k] - f.values(&m).unwrap()[k]) / (2.0 * h)
}

#[test]
fn newton_while_loop_values_and_partials() {
    let f = compile(cbrt());
    for a in [1.0, 2.0, 8.0, 27.5, 1000.0] {
        let out = f.values(&[a]).unwrap();
        assert_close(out[0], f64::cbrt(a), 1e-14, "cbrt");
        assert_close(out[1], f64::cbrt(a).powi(2), 1e-14, "cbrt^2");
        let jac = f.jacobian(&[a]).unwrap();
        // Exact: d cbrt(a)/da = 1 / (3 a^(2/3)); d a^(2/3)/da = 2 / (3 a^(1/3)).
        assert_close(jac[0][0], 1.0 / (3.0 * a.powf(2.0 / 3.0)), 1e-12, "d cbrt");
        assert_close(jac[1][0], 2.0 / (3.0 * a.cbrt()), 1e-12, "d cbrt^2");
        assert_close(jac[0][0], fd(&f, &[a], 0, 0), 1e-6, "fd cbrt");
        assert_close(jac[1][0], fd(&f, &[a], 1, 0), 1e-6, "fd cbrt^2");
    }
}

#[test]
fn run_time_for_loop_and_early_return() {
    let f = compile(power_sum());
    let exact = |x: f64, n: i32| (1..=n).map(|i| f64::from(i) * x.powi(i)).sum::<f64>();
    for (x, u) in [(0.5, 0.2), (0.5, 3.7), (1.3, 5.0), (-0.7, 4.2)] {
        let out = f.values(&[x, u]).unwrap();
        assert_close(out[0], exact(x, u.floor() as i32), 1e-14, "sum");
        let jac = f.jacobian(&[x, u]).unwrap();
        assert_close(jac[0][0], fd(&f, &[x, u], 0, 0), 1e-6, "d/dx");
        // Piecewise constant in u away from integers.
        assert_eq!(jac[0][1], 0.0);
    }
    assert_eq!(f.values(&[2.0, -1.0]).unwrap(), vec![-1.0]);
}

#[test]
fn an_unassigned_output_is_nan_and_asserts_fail_with_their_message() {
    let f = compile(Function {
        name: "checked".into(),
        n_inputs: 1,
        n_vars: 2,
        outputs: vec![1],
        body: vec![
            FnStmt::Assert {
                condition: cmp(CmpOp::Ge, v(0), c(0.0)),
                message: "needs u >= 0".into(),
                span: None,
            },
            FnStmt::If {
                branches: vec![(cmp(CmpOp::Gt, v(0), c(1.0)), vec![set(1, v(0))])],
                else_body: vec![],
            },
        ],
        span: None,
        impure: false,
    });
    assert_eq!(f.values(&[2.0]).unwrap(), vec![2.0]);
    assert!(f.values(&[0.5]).unwrap()[0].is_nan());
    let e = f.values(&[-1.0]).unwrap_err();
    assert!(e.contains("needs u >= 0") && e.contains("checked"), "{e}");
}

#[test]
fn an_endless_loop_is_an_error_naming_the_function() {
    let f = compile(Function {
        name: "forever".into(),
        n_inputs: 1,
        n_vars: 1,
        outputs: vec![0],
        body: vec![FnStmt::While {
            condition: c(1.0),
            body: vec![set(0, bin(BinaryOp::Add, v(0), c(1.0)))],
        }],
        span: None,
        impure: false,
    });
    let e = f.values(&[0.0]).unwrap_err();
    assert!(
        e.contains("`forever`") && e.contains("loop iterations"),
        "{e}"
    );
}

#[test]
fn break_leaves_the_innermost_loop_and_calls_reach_other_compiled_functions() {
    // first k in 1:100 with k^2 > u, through a call of `sq@0`.
    let sq = Function {
        name: "sq".into(),
        n_inputs: 1,
        n_vars: 2,
        outputs: vec![1],
        body: vec![set(1, bin(BinaryOp::Mul, v(0), v(0)))],
        span: None,
        impure: false,
    };
    let first = Function {
        name: "first".into(),
        n_inputs: 1,
        n_vars: 3,
        outputs: vec![1],
        body: vec![FnStmt::For {
            var: 2,
            start: c(1.0),
            step: c(1.0),
            stop: c(100.0),
            body: vec![
                set(1, v(2)),
                FnStmt::If {
                    branches: vec![(
                        cmp(
                            CmpOp::Gt,
                            FnExpr::Call {
                                function: "sq@0".into(),
                                args: vec![v(2)],
                            },
                            v(0),
                        ),
                        vec![FnStmt::Break],
                    )],
                    else_body: vec![],
                },
            ],
        }],
        span: None,
        impure: false,
    };
    let f = fninterp::compile(&[sq, first], "first", &no_callees).unwrap();
    assert_eq!(f.values(&[10.0]).unwrap(), vec![4.0]);
    assert_eq!(f.values(&[99.0]).unwrap(), vec![10.0]);
}
