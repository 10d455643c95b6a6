//! Simulation fixtures: every `test-fixtures/sim/*.mo` with a `.toml`
//! (stop time, interval, solver tolerance, comparison tolerance `atol`,
//! optional `solver`) is flattened, built into a DAE, lowered and
//! simulated; each column of its reference `.csv` (computed analytically)
//! is compared at the reference times within `atol`, never snapshotted.
//! The DAE of each fixture is snapshotted through its `Display`
//! (`.dae.snap`). New fixtures need no Rust code.
#![allow(clippy::disallowed_methods, reason = "tests read fixtures from disk")]

use causa_ide::simulate::{SimulateOptions, simulate};
use causa_ide::{AnalysisHost, Change, Flattener, FsLoader, LibraryRoots};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// `key = value` lines of the fixture's `.toml` (comments with `#`).
fn settings(path: &Path) -> HashMap<String, String> {
    let text = std::fs::read_to_string(path.with_extension("toml")).unwrap_or_default();
    text.lines()
        .filter_map(|l| {
            let l = l.split('#').next()?.trim();
            let (k, v) = l.split_once('=')?;
            Some((k.trim().to_owned(), v.trim().trim_matches('"').to_owned()))
        })
        .collect()
}

fn session(path: &Path) -> (AnalysisHost, Flattener, causa_base::FileId, String) {
    let text = std::fs::read_to_string(path).expect("fixture is readable");
    let mut host = AnalysisHost::new(Arc::new(FsLoader), LibraryRoots::new());
    // The fixture's own path, so files it names (table files) resolve
    // beside it.
    let name = path;
    let mut change = Change::new();
    change.set_file_text(name, text.as_str());
    host.apply_change(change);
    let file = host.load_file(name).expect("overlay");
    let model = host
        .analysis()
        .file(file)
        .ast
        .class_names()
        .last()
        .expect("a class")
        .to_owned();
    let mut flattener = Flattener::new();
    flattener.add_standalone(file);
    (host, flattener, file, model)
}

#[test]
fn sim_fixtures_match_their_references() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../test-fixtures/sim");
    let mut fixtures: Vec<_> = std::fs::read_dir(&dir)
        .expect("fixture folder")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "mo"))
        .collect();
    fixtures.sort();
    assert!(fixtures.len() >= 6, "{fixtures:?}");
    for path in fixtures {
        let s = settings(&path);
        let num = |k: &str| s.get(k).and_then(|v| v.parse::<f64>().ok());
        let options = SimulateOptions {
            stop: num("stop"),
            interval: num("interval"),
            tolerance: num("tolerance"),
            method: match s.get("solver").map(String::as_str) {
                Some("rk45") => causa_ide::simulate::Method::Rk45,
                _ => causa_ide::simulate::Method::Bdf,
            },
            ..SimulateOptions::default()
        };
        let atol = num("atol").unwrap_or(1e-6);
        let (mut host, mut flattener, file, model) = session(&path);
        let run = simulate(&mut host, &mut flattener, Some(file), &model, &options);
        let Some(result) = &run.result else {
            panic!(
                "{}: {:?}\n{:#?}",
                path.display(),
                run.error,
                run.diagnostics
            );
        };
        let reference = std::fs::read_to_string(path.with_extension("csv")).expect("reference");
        let mut lines = reference.lines();
        let header: Vec<&str> = lines.next().expect("header").split(',').collect();
        let mut compared = 0;
        for line in lines {
            let row: Vec<f64> = line
                .split(',')
                .map(|v| v.parse().expect("number"))
                .collect();
            let t = row[0];
            // The last row at this time: after the event when one happens there.
            let k = (0..result.len())
                .rev()
                .find(|&k| (result.time[k] - t).abs() <= 1e-9)
                .unwrap_or_else(|| panic!("{}: no result row at t = {t}", path.display()));
            for (j, name) in header.iter().enumerate().skip(1) {
                let col = result
                    .names
                    .iter()
                    .position(|n| n == name)
                    .unwrap_or_else(|| panic!("{}: no signal `{name}`", path.display()));
                let got = result.row(k)[col];
                assert!(
                    (got - row[j]).abs() <= atol * (1.0 + row[j].abs()),
                    "{}: {name} at t = {t}: {got} vs reference {}",
                    path.display(),
                    row[j]
                );
                compared += 1;
            }
        }
        assert!(compared > 0, "{}", path.display());
    }
}

#[test]
fn dae_snapshots() {
    insta::glob!("../../../test-fixtures", "sim/*.mo", |path| {
        let (mut host, mut flattener, _, model) = session(path);
        let flat = flattener.flatten(&mut host, &model);
        let flat_model = flat.model.as_ref().expect("the fixture flattens");
        let (dae, diagnostics) = causa_dae::build_dae(flat_model, &causa_dae::Config::default());
        let mut out = String::new();
        for d in &diagnostics {
            out.push_str(&format!(
                "{}[{}] {}\n",
                if d.is_error() { "error" } else { "warning" },
                d.code,
                d.message
            ));
        }
        if let Some(dae) = dae {
            out.push_str(&dae.to_string());
        }
        insta::assert_snapshot!(out);
    });
}

/// The event location of `start-crossing.mo`: a crossing function exactly
/// 0 at the start (`time > 0`, its side taken) gives an event right after
/// it at a time the step's scale resolves, a normal number (the secant
/// point from a crossing function of 0 was the start plus a subnormal,
/// 4.6e-313 s in an MSL thyristor bridge, a time XLA flushes to 0); a root
/// at an output point (the pulses at 0.25, 0.5, 0.75) has its rows at that
/// point, none apart.
#[test]
fn events_at_the_start_and_at_output_points_are_located_exactly() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../test-fixtures/sim/start-crossing.mo");
    let (mut host, mut flattener, file, model) = session(&path);
    let options = SimulateOptions {
        stop: Some(0.875),
        interval: Some(0.125),
        tolerance: Some(1e-8),
        ..SimulateOptions::default()
    };
    let run = simulate(&mut host, &mut flattener, Some(file), &model, &options);
    let result = run.result.expect("simulates");
    let first_event = result
        .time
        .iter()
        .copied()
        .find(|&t| t > 0.0)
        .expect("a row after the start");
    assert!(
        (f64::MIN_POSITIVE..=1e-12).contains(&first_event),
        "first row after the start at t = {first_event:e}"
    );
    for point in [0.25, 0.5, 0.75] {
        let near: Vec<f64> = result
            .time
            .iter()
            .copied()
            .filter(|t| (t - point).abs() < 0.06)
            .collect();
        assert!(near.len() >= 2, "the event's rows near {point}: {near:?}");
        assert!(
            near.iter().all(|&t| t == point),
            "rows near the pulse at {point} off its output point: {near:?}"
        );
    }
}
