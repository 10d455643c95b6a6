//! Hand-built Solver IR models shared by the tests and the benchmark.
#![allow(dead_code, reason = "each test binary uses a subset")]

use causa_ir::solve::{CmpOp, Model, Relation, UnaryOp};
use causa_sim::build::{ModelBuilder, ProgramBuilder};

/// xorshift64*, so the property tests need no dependency.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `der(x) = -k x`, `x(0) = 1`; output `der(x)`.
pub fn decay(k: f64) -> Model {
    let mut m = ModelBuilder::new("Decay");
    m.state("x", 1.0);
    m.parameter("k", k);
    let mut f = ProgramBuilder::new("rhs", 1);
    let (x, k) = (f.x(0), f.p(0));
    let kx = f.mul(k, x);
    let r = f.neg(kx);
    f.store(0, r);
    m.ode(f.finish(), ProgramBuilder::new("algebraics", 0).finish());
    let mut o = ProgramBuilder::new("outputs", 1);
    let d = o.xdot(0);
    o.store(0, d);
    m.outputs(o.finish(), &["der(x)"]);
    m.finish()
}

/// `der(x) = v`, `der(v) = -w² x`, with the energy as an algebraic.
pub fn oscillator(w: f64) -> Model {
    let mut m = ModelBuilder::new("Oscillator");
    m.state("x", 1.0);
    m.state("v", 0.0);
    m.algebraic("energy", 0.0);
    m.parameter("w", w);
    let mut f = ProgramBuilder::new("rhs", 2);
    let (x, v, w) = (f.x(0), f.x(1), f.p(0));
    f.store(0, v);
    let w2 = f.powi(w, 2);
    let a = f.mul(w2, x);
    let a = f.neg(a);
    f.store(1, a);
    let mut g = ProgramBuilder::new("algebraics", 1);
    let (x, v, w) = (g.x(0), g.x(1), g.p(0));
    let half = g.c(0.5);
    let v2 = g.powi(v, 2);
    let wx = g.mul(w, x);
    let wx2 = g.powi(wx, 2);
    let s = g.add(v2, wx2);
    let e = g.mul(half, s);
    g.store(0, e);
    m.ode(f.finish(), g.finish());
    m.finish()
}

/// Van der Pol: `der(x) = v`, `der(v) = mu ((1 - x²) v) - x`.
pub fn van_der_pol(mu: f64) -> Model {
    let mut m = ModelBuilder::new("VanDerPol");
    m.state("x", 2.0);
    m.state("v", 0.0);
    m.parameter("mu", mu);
    let mut f = ProgramBuilder::new("rhs", 2);
    let (x, v, mu) = (f.x(0), f.x(1), f.p(0));
    f.store(0, v);
    let one = f.c(1.0);
    let x2 = f.mul(x, x);
    let a = f.sub(one, x2);
    let a = f.mul(a, v);
    let a = f.mul(mu, a);
    let a = f.sub(a, x);
    f.store(1, a);
    m.ode(f.finish(), ProgramBuilder::new("algebraics", 0).finish());
    m.finish()
}

/// Robertson in residual (mass-matrix DAE) form: states y1, y2, algebraic y3.
pub fn robertson() -> Model {
    let mut m = ModelBuilder::new("Robertson");
    m.state("y1", 1.0);
    m.state("y2", 0.0);
    m.algebraic("y3", 0.0);
    m.parameter("k1", 0.04);
    m.parameter("k2", 1e4);
    m.parameter("k3", 3e7);
    let mut f = ProgramBuilder::new("residual", 3);
    let (y1, y2, y3) = (f.x(0), f.x(1), f.y(0));
    let (d1, d2) = (f.xdot(0), f.xdot(1));
    let (k1, k2, k3) = (f.p(0), f.p(1), f.p(2));
    let a = f.mul(k1, y1);
    let b = f.mul(y2, y3);
    let b = f.mul(k2, b);
    let c = f.mul(y2, y2);
    let c = f.mul(k3, c);
    // der(y1) = -k1 y1 + k2 y2 y3
    let r1 = f.sub(b, a);
    let r1 = f.sub(d1, r1);
    f.store(0, r1);
    // der(y2) = k1 y1 - k2 y2 y3 - k3 y2²
    let r2 = f.sub(a, b);
    let r2 = f.sub(r2, c);
    let r2 = f.sub(d2, r2);
    f.store(1, r2);
    // 0 = y1 + y2 + y3 - 1
    let one = f.c(1.0);
    let s = f.add(y1, y2);
    let s = f.add(s, y3);
    let s = f.sub(s, one);
    f.store(2, s);
    m.dae(f.finish(), vec![true, true, false]);
    m.finish()
}

/// The bouncing ball: `der(h) = v`, `der(v) = -g`,
/// `when h < 0 then reinit(v, -e * pre(v)) end when`.
pub fn bouncing_ball(e: f64) -> Model {
    let mut m = ModelBuilder::new("BouncingBall");
    m.state("h", 1.0);
    m.state("v", 0.0);
    m.parameter("g", 9.81);
    m.parameter("e", e);
    m.discrete("$whenCondition1", 0.0);
    let mut f = ProgramBuilder::new("rhs", 2);
    let (v, g) = (f.x(1), f.p(0));
    f.store(0, v);
    let a = f.neg(g);
    f.store(1, a);
    m.ode(f.finish(), ProgramBuilder::new("algebraics", 0).finish());
    let mut z = ProgramBuilder::new("zero_crossings", 1);
    let h = z.x(0);
    z.store(0, h);
    m.zero_crossings(z.finish());
    let mut u = ProgramBuilder::new("update", 3);
    let (h, v, e, pre_c) = (u.x(0), u.x(1), u.p(1), u.d(0));
    let zero = u.c(0.0);
    let c = u.cmp(CmpOp::Lt, h, zero, Relation::Event(0));
    let not_pre = u.un(UnaryOp::Not, pre_c);
    let edge = u.bin(causa_ir::solve::BinaryOp::And, c, not_pre);
    let ev = u.mul(e, v);
    let bounced = u.neg(ev);
    let v_new = u.select(edge, bounced, v);
    u.store(0, h);
    u.store(1, v_new);
    u.store(2, c);
    m.update(u.finish());
    m.finish()
}

/// `der(x) = u`; `when sample(0, 0.1) then u = pre(u) + 1; end when`.
pub fn sampled_counter() -> Model {
    let mut m = ModelBuilder::new("Sampled");
    m.state("x", 0.0);
    m.discrete("u", 0.0);
    m.discrete("$sample1", 0.0);
    m.sample(0.0, Some(0.1), Some(1));
    let mut f = ProgramBuilder::new("rhs", 1);
    let u = f.d(0);
    f.store(0, u);
    m.ode(f.finish(), ProgramBuilder::new("algebraics", 0).finish());
    let mut up = ProgramBuilder::new("update", 3);
    let (x, u, s) = (up.x(0), up.d(0), up.d(1));
    let one = up.c(1.0);
    let inc = up.add(u, one);
    let u_new = up.select(s, inc, u);
    up.store(0, x);
    up.store(1, u_new);
    up.store(2, s);
    m.update(up.finish());
    m.finish()
}

/// A chain of `n` masses between springs (2n states), fixed at both ends.
pub fn oscillator_chain(n: usize) -> Model {
    let mut m = ModelBuilder::new("Chain");
    for i in 0..n {
        m.state(
            &format!("mass[{}].s", i + 1),
            if i == 0 { 0.1 } else { 0.0 },
        );
    }
    for i in 0..n {
        m.state(&format!("mass[{}].v", i + 1), 0.0);
    }
    m.parameter("c", 100.0);
    m.parameter("d", 0.1);
    let mut f = ProgramBuilder::new("rhs", 2 * n);
    let (c, d) = (f.p(0), f.p(1));
    let zero = f.c(0.0);
    let s: Vec<_> = (0..n).map(|i| f.x(i)).collect();
    let v: Vec<_> = (0..n).map(|i| f.x(n + i)).collect();
    for i in 0..n {
        f.store(i, v[i]);
        let left = if i == 0 { zero } else { s[i - 1] };
        let right = if i + 1 == n { zero } else { s[i + 1] };
        let a = f.sub(left, s[i]);
        let b = f.sub(right, s[i]);
        let spring = f.add(a, b);
        let spring = f.mul(c, spring);
        let damp = f.mul(d, v[i]);
        let acc = f.sub(spring, damp);
        f.store(n + i, acc);
    }
    m.ode(f.finish(), ProgramBuilder::new("algebraics", 0).finish());
    m.finish()
}
