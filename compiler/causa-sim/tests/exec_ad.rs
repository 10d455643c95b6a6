//! Backends and forward-mode AD on hand-built and random programs.

use causa_ir::solve::{BinaryOp, CmpOp, Op, Program, Relation, Slot, UnaryOp};
use causa_sim::ad::{self, Partials};
use causa_sim::build::ProgramBuilder;
use causa_sim::exec::{Backend, Inputs, Interpreter};
use causa_sim::functions::{FunctionTable, NativeFn, Registry};
use causa_sim::jit::Jit;
use common::Rng;

fn hypot_fn() -> Registry {
    let mut r = Registry::new();
    r.register(NativeFn {
        name: "hypot".into(),
        arity: 2,
        f: std::sync::Arc::new(|a: &[f64]| a[0].hypot(a[1])),
        partials: vec![
            std::sync::Arc::new(|a: &[f64]| a[0] / a[0].hypot(a[1])),
            std::sync::Arc::new(|a: &[f64]| a[1] / a[0].hypot(a[1])),
        ],
    });
    r
}

fn table() -> FunctionTable {
    hypot_fn()
        .resolve(&[causa_ir::solve::FunctionRef {
            name: "hypot".into(),
            arity: 2,
            span: None,
        }])
        .unwrap()
}

const SMOOTH_UNARY: [UnaryOp; 9] = [
    UnaryOp::Neg,
    UnaryOp::Sin,
    UnaryOp::Cos,
    UnaryOp::Atan,
    UnaryOp::Tanh,
    UnaryOp::Sinh,
    UnaryOp::Exp,
    UnaryOp::Sqrt,
    UnaryOp::Log,
];

/// A random program over x[0..3] and y[0..2]; `smooth` keeps to operations
/// that are differentiable on the sampled domain (arguments are kept in
/// ranges where sqrt/log/asin are defined by squashing them first).
fn random_program(rng: &mut Rng, n_inst: usize, smooth: bool) -> Program {
    let mut b = ProgramBuilder::new("random", 3);
    let mut regs = vec![b.x(0), b.x(1), b.x(2), b.y(0), b.y(1), b.t(), b.p(0)];
    for _ in 0..n_inst {
        let pick = |rng: &mut Rng, regs: &Vec<causa_ir::solve::Reg>| regs[rng.below(regs.len())];
        let a = pick(rng, &regs);
        let c = pick(rng, &regs);
        let r = match rng.below(if smooth { 7 } else { 10 }) {
            0 => {
                let op = [BinaryOp::Add, BinaryOp::Sub, BinaryOp::Mul][rng.below(3)];
                b.bin(op, a, c)
            }
            1 => {
                // a / (1 + c²) stays finite.
                let one = b.c(1.0);
                let c2 = b.mul(c, c);
                let den = b.add(one, c2);
                b.div(a, den)
            }
            2 => {
                let op = SMOOTH_UNARY[rng.below(SMOOTH_UNARY.len())];
                let arg = match op {
                    UnaryOp::Sqrt | UnaryOp::Log => {
                        // 1 + a² > 0
                        let one = b.c(1.0);
                        let a2 = b.mul(a, a);
                        b.add(one, a2)
                    }
                    UnaryOp::Exp | UnaryOp::Sinh => b.un(UnaryOp::Tanh, a),
                    _ => a,
                };
                b.un(op, arg)
            }
            3 => {
                let n = rng.below(4) as i32 - 1;
                let t = b.un(UnaryOp::Tanh, a);
                let two = b.c(2.0);
                let base = b.add(two, t);
                b.powi(base, n)
            }
            4 => {
                let t = b.un(UnaryOp::Tanh, a);
                let two = b.c(2.0);
                let base = b.add(two, t);
                let e = b.un(UnaryOp::Atan, c);
                b.bin(BinaryOp::Pow, base, e)
            }
            5 => b.bin(BinaryOp::Atan2, a, c),
            6 => b.call(0, &[a, c]),
            7 => {
                let op = [
                    CmpOp::Lt,
                    CmpOp::Le,
                    CmpOp::Gt,
                    CmpOp::Ge,
                    CmpOp::Eq,
                    CmpOp::Ne,
                ][rng.below(6)];
                let k = b.cmp(op, a, c, Relation::NoEvent);
                b.select(k, a, c)
            }
            8 => {
                let op = [
                    BinaryOp::Min,
                    BinaryOp::Max,
                    BinaryOp::Mod,
                    BinaryOp::Rem,
                    BinaryOp::DivTrunc,
                ][rng.below(5)];
                b.bin(op, a, c)
            }
            _ => {
                let op = [
                    UnaryOp::Abs,
                    UnaryOp::Sign,
                    UnaryOp::Floor,
                    UnaryOp::Ceil,
                    UnaryOp::Tan,
                    UnaryOp::Log10,
                    UnaryOp::Cosh,
                    UnaryOp::Not,
                ][rng.below(8)];
                b.un(op, a)
            }
        };
        regs.push(r);
    }
    let n = regs.len();
    for i in 0..3 {
        let r = regs[n - 1 - rng.below(n.min(6))];
        b.store(i, r);
        let _ = i;
    }
    b.finish()
}

fn eval(
    backend: &mut dyn Backend,
    index: usize,
    x: &[f64],
    y: &[f64],
    dx: &[f64],
    dy: &[f64],
) -> Vec<f64> {
    let mut out = vec![0.0; 3];
    let inputs = Inputs {
        t: 0.3,
        x,
        y,
        p: &[1.7],
        dx,
        dy,
        ..Inputs::default()
    };
    backend.eval(index, &inputs, &mut out);
    out
}

#[test]
fn interpreter_and_jit_agree_bit_for_bit_on_random_programs() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let functions = table();
    let programs: Vec<Program> = (0..40)
        .map(|_| random_program(&mut rng, 60, false))
        .collect();
    let mut interp = Interpreter::new(&programs, functions.clone()).unwrap();
    let mut jit = Jit::new(&programs, functions).unwrap();
    for (i, _) in programs.iter().enumerate() {
        for _ in 0..5 {
            let x: Vec<f64> = (0..3).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let y: Vec<f64> = (0..2).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let a = eval(&mut interp, i, &x, &y, &[], &[]);
            let b = eval(&mut jit, i, &x, &y, &[], &[]);
            for (p, q) in a.iter().zip(&b) {
                assert!(
                    p.to_bits() == q.to_bits() || (p.is_nan() && q.is_nan()),
                    "program {i}: interpreter {p:e} vs JIT {q:e}\n{}",
                    programs[i]
                );
            }
        }
    }
}

#[test]
fn jvp_matches_central_differences_on_random_programs() {
    let mut rng = Rng(0x1234_5678_9ABC_DEF1);
    let functions = table();
    for case in 0..60 {
        let program = random_program(&mut rng, 30, true);
        let mut partials = Partials::new(&functions);
        let jvp = ad::jvp(&program, &[Slot::X, Slot::Y], &functions, &mut partials).unwrap();
        let table = partials.finish(&functions);
        let mut be = Interpreter::new(&[program.clone(), jvp.clone()], table).unwrap();
        let x: Vec<f64> = (0..3).map(|_| rng.uniform(-1.5, 1.5)).collect();
        let y: Vec<f64> = (0..2).map(|_| rng.uniform(-1.5, 1.5)).collect();
        let dx: Vec<f64> = (0..3).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let dy: Vec<f64> = (0..2).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let exact = eval(&mut be, 1, &x, &y, &dx, &dy);
        let h = 1e-6;
        let shift = |s: f64| -> (Vec<f64>, Vec<f64>) {
            (
                x.iter().zip(&dx).map(|(a, d)| a + s * d).collect(),
                y.iter().zip(&dy).map(|(a, d)| a + s * d).collect(),
            )
        };
        let (xp, yp) = shift(h);
        let (xm, ym) = shift(-h);
        let fp = eval(&mut be, 0, &xp, &yp, &[], &[]);
        let fm = eval(&mut be, 0, &xm, &ym, &[], &[]);
        for i in 0..3 {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let scale = 1.0 + exact[i].abs();
            assert!(
                (fd - exact[i]).abs() <= 1e-5 * scale,
                "case {case} out {i}: jvp {} vs fd {fd}\n{program}",
                exact[i]
            );
        }
        // The structural pattern covers every nonzero of the JVP.
        let pattern = ad::sparsity(&program, &[(Slot::X, 0), (Slot::Y, 3)], 5);
        for i in 0..3 {
            let mut only = [0.0; 5];
            for &c in pattern.row(i) {
                only[c as usize] = 1.0;
            }
            let (ox, oy) = only.split_at(3);
            let (dxm, dym): (Vec<f64>, Vec<f64>) = (
                ox.iter().zip(&dx).map(|(m, d)| m * d).collect(),
                oy.iter().zip(&dy).map(|(m, d)| m * d).collect(),
            );
            let masked = eval(&mut be, 1, &x, &y, &dxm, &dym);
            assert_eq!(
                masked[i],
                exact[i],
                "case {case} row {i}: pattern {:?}",
                pattern.row(i)
            );
        }
    }
}

#[test]
fn jvp_of_hand_derived_cases() {
    // f0 = x0² sin(x1), f1 = x0 / x1, f2 = exp(x0 x1) + hypot(x0, x1)
    let functions = table();
    let mut b = ProgramBuilder::new("f", 3);
    let (x0, x1) = (b.x(0), b.x(1));
    let sq = b.powi(x0, 2);
    let s = b.un(UnaryOp::Sin, x1);
    let f0 = b.mul(sq, s);
    b.store(0, f0);
    let f1 = b.div(x0, x1);
    b.store(1, f1);
    let p = b.mul(x0, x1);
    let e = b.un(UnaryOp::Exp, p);
    let h = b.call(0, &[x0, x1]);
    let f2 = b.add(e, h);
    b.store(2, f2);
    let program = b.finish();
    let mut partials = Partials::new(&functions);
    let jvp = ad::jvp(&program, &[Slot::X], &functions, &mut partials).unwrap();
    let table = partials.finish(&functions);
    let mut be = Jit::new(&[jvp], table).unwrap();
    let (a, c) = (1.3_f64, 0.7_f64);
    let col = |be: &mut Jit, dx: [f64; 2]| {
        let mut out = vec![0.0; 3];
        let inputs = Inputs {
            x: &[a, c],
            dx: &dx,
            ..Inputs::default()
        };
        be.eval(0, &inputs, &mut out);
        out
    };
    let j0 = col(&mut be, [1.0, 0.0]);
    let j1 = col(&mut be, [0.0, 1.0]);
    let r = a.hypot(c);
    let expect0 = [2.0 * a * c.sin(), 1.0 / c, c * (a * c).exp() + a / r];
    let expect1 = [a * a * c.cos(), -a / (c * c), a * (a * c).exp() + c / r];
    for i in 0..3 {
        assert!(
            (j0[i] - expect0[i]).abs() < 1e-14 * (1.0 + expect0[i].abs()),
            "d/dx0 row {i}"
        );
        assert!(
            (j1[i] - expect1[i]).abs() < 1e-14 * (1.0 + expect1[i].abs()),
            "d/dx1 row {i}"
        );
    }
    let pattern = ad::sparsity(&program, &[(Slot::X, 0)], 2);
    assert_eq!(pattern.nnz(), 6);
}

#[test]
fn sparsity_of_a_chain_is_tridiagonal_blocks() {
    let model = common::oscillator_chain(10);
    let rhs = &model.ode.as_ref().unwrap().rhs;
    let pattern = ad::sparsity(rhs, &[(Slot::X, 0)], 20);
    // rows 0..10: one entry (v_i); rows 10..20: s_{i-1}, s_i, s_{i+1}, v_i.
    assert_eq!(pattern.row(0), &[10]);
    assert_eq!(pattern.row(13), &[2, 3, 4, 13]);
    assert_eq!(pattern.nnz(), 10 + 10 * 4 - 2);
}

#[test]
fn invalid_programs_are_rejected_with_a_message() {
    let mut p = Program::new("bad", 1);
    p.insts.push(causa_ir::solve::Inst {
        op: Op::Store {
            index: 0,
            src: causa_ir::solve::Reg(3),
        },
        span: None,
    });
    let err = Interpreter::new(&[p], FunctionTable::default())
        .err()
        .unwrap();
    assert!(
        err.message.contains("before it is defined"),
        "{}",
        err.message
    );
}

#[test]
fn display_is_deterministic() {
    let model = common::bouncing_ball(0.8);
    let text = model.to_string();
    assert_eq!(text, model.clone().to_string());
    assert!(text.contains("lt r"), "{text}");
    assert!(text.contains("event z0"), "{text}");
}

mod common;

/// MLS 8.5: a relation that generates events reads its held value when the
/// evaluation passes one (1.0 or 0.0), and compares literally where the
/// held value is NaN or missing; both backends alike.
#[test]
fn event_relations_read_their_held_values_in_both_backends() {
    // out[0] = (x0 < x1, crossing 0); out[1] = (x0 > x1, crossing 2);
    // out[2] = noEvent(x0 < x1).
    let mut b = ProgramBuilder::new("held", 3);
    let (x0, x1) = (b.x(0), b.x(1));
    let lt = b.cmp(CmpOp::Lt, x0, x1, Relation::Event(0));
    b.store(0, lt);
    let gt = b.cmp(CmpOp::Gt, x0, x1, Relation::Event(2));
    b.store(1, gt);
    let plain = b.cmp(CmpOp::Lt, x0, x1, Relation::NoEvent);
    b.store(2, plain);
    let programs = [b.finish()];
    let functions = FunctionTable::default();
    let mut interp = Interpreter::new(&programs, functions.clone()).unwrap();
    let mut jit = Jit::new(&programs, functions).unwrap();
    let x = [1.0, 2.0, 0.0];
    let nan = f64::NAN;
    // (held values, expected outputs): literal 1 < 2 is true, 1 > 2 false.
    let cases: [(&[f64], [f64; 3]); 5] = [
        (&[], [1.0, 0.0, 1.0]),
        (&[nan, nan, nan], [1.0, 0.0, 1.0]),
        (&[0.0, nan, 1.0], [0.0, 1.0, 1.0]),
        (&[1.0, 0.0, nan], [1.0, 0.0, 1.0]),
        // Too short for crossing 2: every relation is literal.
        (&[0.0], [1.0, 0.0, 1.0]),
    ];
    for (held, want) in cases {
        for backend in [&mut interp as &mut dyn Backend, &mut jit] {
            let mut out = vec![0.0; 3];
            let inputs = Inputs {
                t: 0.0,
                x: &x,
                held,
                ..Inputs::default()
            };
            backend.eval(0, &inputs, &mut out);
            assert_eq!(out, want, "{} with held {held:?}", backend.name());
        }
    }
}
