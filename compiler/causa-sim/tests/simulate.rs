//! Simulations of hand-built Solver IR models against closed forms and
//! published values. Results are compared with tolerances, never snapshots.

use causa_sim::exec::BackendKind;
use causa_sim::functions::Registry;
use causa_sim::{Method, SimConfig, SimResult, simulate};

mod common;

fn run(model: &causa_ir::solve::Model, config: SimConfig) -> (SimResult, causa_sim::SimStats) {
    simulate(model, &Registry::new(), &config).unwrap_or_else(|e| panic!("{}: {e}", model.name))
}

/// Parse a reference CSV (`time,...`) from test-fixtures/sim.
fn reference(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn exponential_decay_matches_the_fixture_with_every_method() {
    let (_, rows) = reference(include_str!(
        "../../../test-fixtures/sim/exponential-decay.csv"
    ));
    let model = common::decay(2.0);
    for (method, tol) in [
        (Method::Rk45, 1e-7),
        (Method::Bdf, 1e-5),
        (Method::Esdirk34, 1e-5),
        (Method::TrBdf2, 1e-4),
    ] {
        let (result, _) = run(
            &model,
            SimConfig {
                stop: 1.0,
                interval: Some(0.1),
                tolerance: 1e-8,
                method,
                ..SimConfig::default()
            },
        );
        assert_eq!(result.len(), rows.len(), "{method:?}");
        let x = result.try_column("x").unwrap();
        let dx = result.try_column("der(x)").unwrap();
        for (k, row) in rows.iter().enumerate() {
            assert!((result.time[k] - row[0]).abs() < 1e-12);
            assert!(
                (x[k] - row[1]).abs() < tol,
                "{method:?} t={} x={} ref={}",
                row[0],
                x[k],
                row[1]
            );
            assert!(
                (dx[k] + 2.0 * row[1]).abs() < 2.0 * tol,
                "{method:?} der(x)"
            );
        }
    }
}

#[test]
fn harmonic_oscillator_keeps_its_energy() {
    let (result, stats) = run(
        &common::oscillator(2.0),
        SimConfig {
            stop: 10.0,
            interval: Some(0.01),
            tolerance: 1e-10,
            method: Method::Rk45,
            ..SimConfig::default()
        },
    );
    let e = result.try_column("energy").unwrap();
    let x = result.try_column("x").unwrap();
    for (k, &ek) in e.iter().enumerate() {
        assert!((ek - 2.0).abs() < 1e-7, "energy {ek} at {}", result.time[k]);
        assert!((x[k] - (2.0 * result.time[k]).cos()).abs() < 1e-7);
    }
    assert!(stats.steps < 2000, "{stats:?}");
}

#[test]
fn stiff_van_der_pol_with_bdf() {
    let (result, stats) = run(
        &common::van_der_pol(1000.0),
        SimConfig {
            stop: 3000.0,
            interval: Some(1.0),
            tolerance: 1e-6,
            method: Method::Bdf,
            ..SimConfig::default()
        },
    );
    let x = result.try_column("x").unwrap();
    assert!(
        x.iter().all(|v| v.abs() <= 2.01),
        "x leaves the limit cycle"
    );
    // The relaxation period for large mu is about (3 - 2 ln 2) mu = 1614,
    // and x changes sign every half period: near 807, 1614 and 2421.
    let crossings: Vec<f64> = (1..x.len())
        .filter(|&k| x[k - 1] * x[k] < 0.0)
        .map(|k| result.time[k])
        .collect();
    assert_eq!(crossings.len(), 3, "{crossings:?}");
    for (k, t) in crossings.iter().enumerate() {
        let expected = 807.0 * (k + 1) as f64;
        assert!((t - expected).abs() < 20.0, "{crossings:?}");
    }
    assert!(stats.steps < 5000, "{stats:?}");
}

#[test]
fn robertson_dae_with_bdf_matches_published_values() {
    // Reference: SUNDIALS cvRoberts_dns output at t = 4e4
    // (y1 = 3.8988e-02, y2 = 1.6219e-07, y3 = 9.6101e-01), and a run at a
    // much tighter tolerance.
    let model = common::robertson();
    let config = |tolerance| SimConfig {
        stop: 4e4,
        interval: None,
        tolerance,
        method: Method::Bdf,
        ..SimConfig::default()
    };
    let mut model_tol = model.clone();
    model_tol.states[1].nominal = 1e-4;
    let (result, stats) = run(&model_tol, config(1e-6));
    let last = result.row(result.len() - 1);
    assert_eq!(*result.time.last().unwrap(), 4e4);
    let (y1, y2, y3) = (last[0], last[1], last[2]);
    assert!((y1 - 3.8988e-2).abs() < 2e-5, "y1 = {y1}");
    assert!((y2 - 1.6219e-7).abs() < 2e-10, "y2 = {y2}");
    assert!((y3 - 9.6101e-1).abs() < 2e-5, "y3 = {y3}");
    assert!((y1 + y2 + y3 - 1.0).abs() < 1e-10);
    let (tight, _) = run(&model_tol, config(1e-10));
    let t = tight.row(tight.len() - 1);
    assert!(
        (y1 - t[0]).abs() < 1e-5 && (y3 - t[2]).abs() < 1e-5,
        "{last:?} vs {t:?}"
    );
    assert!(stats.steps < 2000, "{stats:?}");
}

#[test]
fn bouncing_ball_bounces_at_the_analytic_times() {
    let (_, rows) = reference(include_str!(
        "../../../test-fixtures/sim/bouncing-ball-events.csv"
    ));
    for method in [Method::Rk45, Method::Bdf] {
        let (result, stats) = run(
            &common::bouncing_ball(0.8),
            SimConfig {
                stop: 2.6,
                interval: Some(0.01),
                tolerance: 1e-10,
                method,
                ..SimConfig::default()
            },
        );
        let v = result.try_column("v").unwrap();
        // Bounces are the events where v jumps; the others (h crossing 0
        // upwards right after a bounce) only reset the relation `h < 0`.
        let bounces: Vec<f64> = (1..result.len())
            .filter(|&i| result.time[i] == result.time[i - 1] && v[i] != v[i - 1])
            .map(|i| result.time[i])
            .collect();
        assert_eq!(
            bounces.len(),
            rows.len(),
            "{method:?}: {bounces:?} {:?}",
            stats.event_times
        );
        for (k, row) in rows.iter().enumerate() {
            let te = bounces[k];
            assert!(
                (te - row[0]).abs() < 1e-6,
                "{method:?} bounce {k}: {te} vs {}",
                row[0]
            );
            // Both sides of the event are in the result, at the same time.
            let i = result.time.iter().position(|&t| t == te).unwrap();
            assert_eq!(result.time[i + 1], te);
            assert!(
                v[i] < 0.0 && v[i + 1] > 0.0,
                "{method:?}: v {} -> {}",
                v[i],
                v[i + 1]
            );
            assert!(
                (v[i + 1] - row[1]).abs() < 1e-5,
                "{method:?}: v after {} vs {}",
                v[i + 1],
                row[1]
            );
        }
    }
}

#[test]
fn sample_events_are_hit_exactly() {
    let (result, stats) = run(
        &common::sampled_counter(),
        SimConfig {
            stop: 1.0,
            interval: Some(0.05),
            tolerance: 1e-8,
            method: Method::Rk45,
            ..SimConfig::default()
        },
    );
    // u = k+1 on [0.1 k, 0.1 (k+1)): x(t) = sum of the steps.
    let u = result.try_column("u").unwrap();
    let x = result.try_column("x").unwrap();
    assert_eq!(stats.event_times.len(), 10, "{:?}", stats.event_times);
    for (k, &t) in stats.event_times.iter().enumerate() {
        assert!((t - 0.1 * (k + 1) as f64).abs() < 1e-14, "{t}");
    }
    for k in 0..result.len() {
        let t = result.time[k];
        let n = (t / 0.1 + 1e-9).floor();
        let exact = 0.1 * 0.5 * n * (n + 1.0) + (n + 1.0) * (t - 0.1 * n);
        assert!(
            (x[k] - exact).abs() < 1e-9,
            "t={t} x={} exact={exact}",
            x[k]
        );
        assert!(u[k] >= 1.0);
    }
    assert_eq!(*u.last().unwrap(), 11.0);
    assert!(!result.names.iter().any(|n| n.starts_with('$')));
}

#[test]
fn interpreter_and_jit_give_the_same_trajectory() {
    let model = common::bouncing_ball(0.7);
    let config = |backend| SimConfig {
        stop: 2.0,
        tolerance: 1e-8,
        method: Method::Rk45,
        backend,
        ..SimConfig::default()
    };
    let (a, sa) = run(&model, config(BackendKind::Interpreter));
    let (b, sb) = run(&model, config(BackendKind::Jit));
    assert_eq!(sa.backend, "interpreter");
    assert_eq!(sb.backend, "cranelift");
    assert_eq!(a.time, b.time);
    assert!(
        a.rows()
            .flatten()
            .zip(b.rows().flatten())
            .all(|(p, q)| p.to_bits() == q.to_bits())
    );
}

#[test]
fn csv_and_mat_writers() {
    let (result, _) = run(
        &common::decay(1.0),
        SimConfig {
            stop: 0.2,
            interval: Some(0.1),
            method: Method::Rk45,
            ..SimConfig::default()
        },
    );
    let mut csv = Vec::new();
    result.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time,x,der(x)"));
    assert_eq!(lines.count(), 3);
    // Every field reads back as the value it was written from.
    for (k, line) in text.lines().skip(1).enumerate() {
        let fields: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(fields[0].to_bits(), result.time[k].to_bits());
        let row: Vec<u64> = result.row(k).iter().map(|v| v.to_bits()).collect();
        let read: Vec<u64> = fields[1..].iter().map(|v| v.to_bits()).collect();
        assert_eq!(read, row);
    }
    let mut mat = Vec::new();
    result.write_mat(&[("k".into(), 1.0)], &mut mat).unwrap();
    // Walk the MAT v4 matrices: name and shape of each.
    let mut pos = 0;
    let mut seen = Vec::new();
    while pos < mat.len() {
        let int = |o: usize| i32::from_le_bytes(mat[pos + o..pos + o + 4].try_into().unwrap());
        let (ty, rows, cols, namelen) =
            (int(0), int(4) as usize, int(8) as usize, int(16) as usize);
        let name = String::from_utf8(mat[pos + 20..pos + 20 + namelen - 1].to_vec()).unwrap();
        let size = match ty {
            0 => 8,
            20 => 4,
            51 => 1,
            _ => panic!("type {ty}"),
        };
        seen.push((name, rows, cols));
        pos += 20 + namelen + rows * cols * size;
    }
    assert_eq!(
        seen,
        vec![
            ("Aclass".into(), 4, 11),
            ("name".into(), 6, 4),
            ("description".into(), 1, 4),
            ("dataInfo".into(), 4, 4),
            ("data_1".into(), 2, 2),
            ("data_2".into(), 3, 3),
        ]
    );
}
