//! `cargo bench -p causa-sim`: RHS evaluation (interpreter vs Cranelift, ns
//! per call) and full simulations (steps, wall time). Prints to stderr.

use causa_sim::exec::BackendKind;
use causa_sim::functions::Registry;
use causa_sim::system::{System, SystemConfig};
use causa_sim::{Method, SimConfig, simulate};
use std::hint::black_box;
use std::time::Instant;

#[path = "../tests/common/mod.rs"]
mod common;

fn rhs_ns(model: &causa_ir::solve::Model, backend: BackendKind) -> (f64, &'static str) {
    let mut sys = System::new(
        model,
        &Registry::new(),
        SystemConfig {
            backend,
            prefer_dae: false,
            deadline: None,
        },
    )
    .expect("system");
    let u = sys.start(model);
    let mut out = vec![0.0; u.len()];
    let n = 200_000;
    for _ in 0..1000 {
        sys.rhs(0.0, &u, &mut out);
    }
    let start = Instant::now();
    for _ in 0..n {
        sys.rhs(0.0, black_box(&u), &mut out);
        black_box(&out);
    }
    (
        start.elapsed().as_nanos() as f64 / n as f64,
        sys.backend_name(),
    )
}

fn main() {
    for n in [10, 100] {
        let model = common::oscillator_chain(n);
        let insts = model.ode.as_ref().map_or(0, |o| o.rhs.insts.len());
        for backend in [BackendKind::Interpreter, BackendKind::Jit] {
            let (ns, name) = rhs_ns(&model, backend);
            eprintln!(
                "rhs chain({n}) [{} states, {insts} instructions] {name:>11}: {ns:8.1} ns/call",
                2 * n
            );
        }
    }
    let runs: Vec<(&str, causa_ir::solve::Model, SimConfig)> = vec![
        (
            "chain(100) rk45",
            common::oscillator_chain(100),
            SimConfig {
                stop: 10.0,
                interval: Some(0.01),
                tolerance: 1e-6,
                method: Method::Rk45,
                ..SimConfig::default()
            },
        ),
        (
            "chain(100) bdf",
            common::oscillator_chain(100),
            SimConfig {
                stop: 10.0,
                interval: Some(0.01),
                tolerance: 1e-6,
                method: Method::Bdf,
                ..SimConfig::default()
            },
        ),
        (
            "robertson bdf to 4e4",
            common::robertson(),
            SimConfig {
                stop: 4e4,
                interval: None,
                tolerance: 1e-6,
                method: Method::Bdf,
                ..SimConfig::default()
            },
        ),
        (
            "van der pol mu=1000 bdf",
            common::van_der_pol(1000.0),
            SimConfig {
                stop: 3000.0,
                interval: Some(1.0),
                tolerance: 1e-6,
                method: Method::Bdf,
                ..SimConfig::default()
            },
        ),
        (
            "bouncing ball rk45",
            common::bouncing_ball(0.8),
            SimConfig {
                stop: 2.6,
                interval: Some(0.01),
                tolerance: 1e-10,
                method: Method::Rk45,
                ..SimConfig::default()
            },
        ),
    ];
    for (label, model, config) in runs {
        let start = Instant::now();
        let (result, stats) = simulate(&model, &Registry::new(), &config).expect(label);
        let wall = start.elapsed();
        eprintln!(
            "{label:<26} steps {:>6}  rhs {:>7}  jvp {:>7}  events {:>3}  rows {:>5}  wall {:>9.3} ms",
            stats.steps,
            stats.rhs_evals,
            stats.jvp_evals,
            stats.events,
            result.len(),
            wall.as_secs_f64() * 1e3
        );
        if label.starts_with("bouncing") {
            let g = 9.81_f64;
            let t1 = (2.0 / g).sqrt();
            let err = (stats.event_times[0] - t1).abs();
            eprintln!("{:<26} first bounce error {err:.2e} s", "");
        }
    }
}
