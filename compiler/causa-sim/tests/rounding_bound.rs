//! `exec::rounding_bound`: the running error bound of a program's outputs
//! holds against a near-exact evaluation and is of the rounding's size.

use causa_ir::solve::{BinaryOp, Op, Program, Slot};
use causa_sim::build::ProgramBuilder;
use causa_sim::exec::{Backend, Inputs, Interpreter, rounding_bound};
use causa_sim::functions::FunctionTable;

mod common;
use common::Rng;

/// A double-double (hi + lo, some 106 bits): error-free sums and products
/// (Knuth's TwoSum, an FMA TwoProd), for the near-exact reference.
#[derive(Clone, Copy)]
struct Dd(f64, f64);

fn two_sum(a: f64, b: f64) -> Dd {
    let s = a + b;
    let bb = s - a;
    Dd(s, (a - (s - bb)) + (b - bb))
}

impl Dd {
    fn add(self, o: Dd) -> Dd {
        let s = two_sum(self.0, o.0);
        let lo = s.1 + self.1 + o.1;
        two_sum(s.0, lo)
    }
    fn neg(self) -> Dd {
        Dd(-self.0, -self.1)
    }
    fn mul(self, o: Dd) -> Dd {
        let p = self.0 * o.0;
        let e = self.0.mul_add(o.0, -p);
        two_sum(p, e + self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: Dd) -> Dd {
        let q = self.0 / o.0;
        // One Newton correction: q + (self - q o) / o.
        let r = self.add(o.mul(Dd(q, 0.0)).neg());
        two_sum(q, r.0 / o.0)
    }
}

fn near_exact(program: &Program, x: &[f64]) -> Vec<Dd> {
    let mut regs: Vec<Dd> = Vec::new();
    let mut out = vec![Dd(0.0, 0.0); program.n_out as usize];
    for inst in &program.insts {
        let r = |k: causa_ir::solve::Reg, regs: &[Dd]| regs[k.0 as usize];
        let v = match &inst.op {
            Op::Const(c) => Dd(*c, 0.0),
            Op::Load {
                slot: Slot::X,
                index,
            } => Dd(x[*index as usize], 0.0),
            Op::Binary(op, a, b) => {
                let (a, b) = (r(*a, &regs), r(*b, &regs));
                match op {
                    BinaryOp::Add => a.add(b),
                    BinaryOp::Sub => a.add(b.neg()),
                    BinaryOp::Mul => a.mul(b),
                    BinaryOp::Div => a.div(b),
                    _ => unreachable!(),
                }
            }
            Op::Store { index, src } => {
                let v = r(*src, &regs);
                out[*index as usize] = v;
                v
            }
            other => unreachable!("{other:?}"),
        };
        regs.push(v);
    }
    out
}

fn run(program: &Program, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let functions = FunctionTable::default();
    let inputs = Inputs {
        x,
        ..Inputs::default()
    };
    let mut interp = Interpreter::new(std::slice::from_ref(program), functions.clone()).unwrap();
    let mut out = vec![0.0; program.n_out as usize];
    interp.eval(0, &inputs, &mut out);
    (out, rounding_bound(program, &functions, &inputs))
}

#[test]
fn the_bound_holds_on_random_arithmetic_against_a_near_exact_evaluation() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut tight = 0;
    for _ in 0..300 {
        let mut b = ProgramBuilder::new("rhs", 1);
        let x: Vec<f64> = (0..4).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let mut regs: Vec<_> = (0..4).map(|i| b.x(i)).collect();
        regs.push(b.c(0.1));
        regs.push(b.c(3.0));
        for _ in 0..30 {
            let (a, c) = (regs[rng.below(regs.len())], regs[rng.below(regs.len())]);
            let r = match rng.below(4) {
                0 => b.add(a, c),
                1 => b.sub(a, c),
                2 => b.mul(a, c),
                // A denominator away from zero: 1 + c^2.
                _ => {
                    let c2 = b.mul(c, c);
                    let one = b.c(1.0);
                    let d = b.add(one, c2);
                    b.div(a, d)
                }
            };
            regs.push(r);
        }
        let last = *regs.last().unwrap();
        b.store(0, last);
        let program = b.finish();
        let (got, bound) = run(&program, &x);
        let exact = near_exact(&program, &x);
        // |got - exact| in double-double: got - hi is exact (Sterbenz).
        let err = ((got[0] - exact[0].0) - exact[0].1).abs();
        assert!(
            err <= bound[0],
            "error {err:e} beyond the bound {:e} ({program})",
            bound[0]
        );
        // Not vacuous: within some hundred unit roundoffs of the value
        // where the program does not cancel.
        if bound[0] <= 1e3 * f64::EPSILON * got[0].abs().max(1e-300) {
            tight += 1;
        }
    }
    assert!(
        tight >= 150,
        "{tight} of 300 bounds within 1e3 eps of the value"
    );
}

#[test]
fn a_cancellation_to_zero_has_the_rounding_of_its_terms() {
    // der(x) = a x1 + b x2 + c x3 at a steady state: exactly zero in the
    // reals, the rounding of terms of size ~1 in doubles (a filter's
    // state derivative at its initial steady state).
    let x = [0.1, 0.1048_1801_6430_9156_5, 0.3];
    let mut b = ProgramBuilder::new("rhs", 2);
    let (x1, x2, x3) = (b.x(0), b.x(1), b.x(2));
    let (ca, cb) = (b.c(-13.182_805_902_376_794), b.c(12.576_851_147_593_915));
    let t1 = b.mul(ca, x1);
    let t2 = b.mul(cb, x2);
    let s = b.add(t1, t2);
    let cc = b.c(-0.5);
    let t3 = b.mul(cc, x3);
    let d = b.add(s, t3);
    b.store(0, d);
    // The same in another order.
    let s2 = b.add(t3, t2);
    let d2 = b.add(s2, t1);
    b.store(1, d2);
    let program = b.finish();
    let (got, bound) = run(&program, &x);
    // The two orders differ by at most the sum of their bounds.
    assert!(
        (got[0] - got[1]).abs() <= bound[0] + bound[1],
        "{got:?} {bound:?}"
    );
    // And each bound is a few unit roundoffs of the terms (~1.3), far
    // from the value's own size where that cancels.
    let terms = (13.182_805_902_376_794 * 0.1) + (12.576_851_147_593_915 * x[1]) + 0.15;
    for e in &bound {
        assert!(
            *e > 0.0 && *e <= 4.0 * f64::EPSILON * terms,
            "{bound:?} vs terms {terms}"
        );
    }
}
