//! Adaptive Dormand–Prince 5(4) (Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! DOPRI5) with FSAL and its 4th-order continuous extension for dense
//! output, used for root finding and the output grid.

use crate::SimError;
use crate::simulate::Stepper;
use crate::system::System;
use std::cell::RefCell;
use std::rc::Rc;

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// `b - b̂`: the embedded error estimate.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];
/// Dense output coefficients (DOPRI5 `CONTD5`).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

pub struct Rk45 {
    sys: Rc<RefCell<System>>,
    rtol: f64,
    atol: Vec<f64>,
    t: f64,
    u: Vec<f64>,
    h: f64,
    k: [Vec<f64>; 7],
    stage: Vec<f64>,
    u_new: Vec<f64>,
    t_prev: f64,
    h_prev: f64,
    /// Dense output `rcont1..5`.
    cont: [Vec<f64>; 5],
    fsal: bool,
    pub steps: u64,
    pub rejected: u64,
}

impl Rk45 {
    pub fn new(sys: Rc<RefCell<System>>, rtol: f64, atol: Vec<f64>, t: f64, u: &[f64]) -> Rk45 {
        let n = u.len();
        let z = || vec![0.0; n];
        let mut rk = Rk45 {
            sys,
            rtol,
            atol,
            t,
            u: u.to_vec(),
            h: 0.0,
            k: [z(), z(), z(), z(), z(), z(), z()],
            stage: z(),
            u_new: z(),
            t_prev: t,
            h_prev: 0.0,
            cont: [z(), z(), z(), z(), z()],
            fsal: false,
            steps: 0,
            rejected: 0,
        };
        rk.restart_at(t, u);
        rk
    }

    fn f(&self, t: f64, u: &[f64], out: &mut [f64]) {
        self.sys.borrow_mut().rhs(t, u, out);
    }

    fn norm(&self, v: &[f64], a: &[f64], b: &[f64]) -> f64 {
        if v.is_empty() {
            return 0.0;
        }
        let sum: f64 = v
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let sc = self.atol[i] + self.rtol * a[i].abs().max(b[i].abs());
                (e / sc).powi(2)
            })
            .sum();
        (sum / v.len() as f64).sqrt()
    }

    pub fn restart_at(&mut self, t: f64, u: &[f64]) {
        self.t = t;
        self.t_prev = t;
        self.h_prev = 0.0;
        self.u.copy_from_slice(u);
        self.fsal = false;
        if self.h == 0.0 {
            self.h = self.initial_step();
        } else {
            // Restart cautiously after a discontinuity.
            self.h = self.initial_step().min(self.h);
        }
    }

    /// Initial step size (Hairer's `HINIT`).
    fn initial_step(&mut self) -> f64 {
        let n = self.u.len();
        let mut f0 = vec![0.0; n];
        self.f(self.t, &self.u, &mut f0);
        let d0 = self.norm(&self.u, &self.u, &self.u);
        let d1 = self.norm(&f0, &self.u, &self.u);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let u1: Vec<f64> = (0..n).map(|i| self.u[i] + h0 * f0[i]).collect();
        let mut f1 = vec![0.0; n];
        self.f(self.t + h0, &u1, &mut f1);
        let diff: Vec<f64> = (0..n).map(|i| f1[i] - f0[i]).collect();
        let d2 = self.norm(&diff, &self.u, &self.u) / h0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(0.2)
        };
        (100.0 * h0).min(h1)
    }
}

impl Stepper for Rk45 {
    fn t(&self) -> f64 {
        self.t
    }

    fn u(&self) -> Vec<f64> {
        self.u.clone()
    }

    fn step(&mut self, t_stop: f64) -> Result<(), SimError> {
        let n = self.u.len();
        if !self.fsal {
            let mut k0 = std::mem::take(&mut self.k[0]);
            self.f(self.t, &self.u, &mut k0);
            self.k[0] = k0;
            self.fsal = true;
        }
        if n == 0 {
            self.t_prev = self.t;
            self.h_prev = t_stop - self.t;
            self.t = t_stop;
            self.steps += 1;
            return Ok(());
        }
        loop {
            let remaining = t_stop - self.t;
            let last = self.h >= remaining * (1.0 - 1e-12);
            let h = if last { remaining } else { self.h };
            if h <= 1e-14 * self.t.abs().max(1.0) {
                return Err(SimError::new(format!("step size {h:e} too small")).at_time(self.t));
            }
            for s in 1..7 {
                for i in 0..n {
                    let mut acc = 0.0;
                    for (j, a) in A[s][..s].iter().enumerate() {
                        acc += a * self.k[j][i];
                    }
                    self.stage[i] = self.u[i] + h * acc;
                }
                let mut ks = std::mem::take(&mut self.k[s]);
                self.f(self.t + C[s] * h, &self.stage, &mut ks);
                self.k[s] = ks;
                if s == 6 {
                    // Stage 7 is evaluated at the 5th-order solution.
                    self.u_new.copy_from_slice(&self.stage);
                }
            }
            let err: Vec<f64> = (0..n)
                .map(|i| h * (0..7).map(|j| E[j] * self.k[j][i]).sum::<f64>())
                .collect();
            let e = self.norm(&err, &self.u, &self.u_new);
            if !e.is_finite() {
                self.h = h * 0.2;
                self.rejected += 1;
                continue;
            }
            let fac = (0.9 * e.powf(-0.2)).clamp(0.2, 10.0);
            if e <= 1.0 {
                for i in 0..n {
                    let ydiff = self.u_new[i] - self.u[i];
                    let bspl = h * self.k[0][i] - ydiff;
                    self.cont[0][i] = self.u[i];
                    self.cont[1][i] = ydiff;
                    self.cont[2][i] = bspl;
                    self.cont[3][i] = ydiff - h * self.k[6][i] - bspl;
                    self.cont[4][i] = h * (0..7).map(|j| D[j] * self.k[j][i]).sum::<f64>();
                }
                self.t_prev = self.t;
                self.h_prev = h;
                self.t = if last { t_stop } else { self.t + h };
                std::mem::swap(&mut self.u, &mut self.u_new);
                self.k.swap(0, 6);
                self.h = if last { self.h.max(h) } else { h * fac };
                self.steps += 1;
                return Ok(());
            }
            self.rejected += 1;
            self.h = h * fac.min(1.0);
        }
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), SimError> {
        if self.h_prev == 0.0 || t == self.t {
            out.copy_from_slice(&self.u);
            return Ok(());
        }
        let theta = (t - self.t_prev) / self.h_prev;
        let theta1 = 1.0 - theta;
        for (i, o) in out.iter_mut().enumerate() {
            let c = |k: usize| self.cont[k][i];
            *o = c(0) + theta * (c(1) + theta1 * (c(2) + theta * (c(3) + theta1 * c(4))));
        }
        Ok(())
    }

    fn restart(&mut self, t: f64, u: &[f64]) -> Result<(), SimError> {
        self.restart_at(t, u);
        Ok(())
    }

    fn steps(&self) -> u64 {
        self.steps
    }
}
