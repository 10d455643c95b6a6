//! The solver-failure suite: every `test-fixtures/sim-fail/*.mo` is a
//! small model that fails in one way (a division by zero, a domain error,
//! a singular or rootless algebraic loop, a finite-time blow-up, Zeno
//! chattering, an event storm, `assert`, a failed index reduction, an
//! inconsistent initialization, a pole) or ends early by `terminate`. Its
//! first line states what the run must report:
//!
//! ```text
//! // expect: error EX001 line=6 time=0.5 tol=1e-3 message=division
//! // expect: ok line=6 time=0.4 tol=1e-6 message=reached 0.4
//! ```
//!
//! `error CODE`: the run fails with a diagnostic of that code whose span
//! starts on `line`, whose message contains `message` and ends with
//! "at time T" within `tol` of `time` (`time=none`: a structural error
//! before any simulation time). `ok`: the run ends normally at `time`
//! (a `terminate`) with a note containing `message` that points at `line`.
//! `solver=rk45` picks the explicit integrator. Every run must end within
//! the wall-time limit. A second line `// gap: <why>` marks a failure mode
//! that is not yet reported as expected: the row must still fail (the test
//! fails once it passes, so the mark is removed with the fix). All
//! fixtures run; the table of expected and got is printed and the test
//! fails if any row without a gap fails.
#![allow(clippy::disallowed_methods, reason = "tests read fixtures from disk")]
#![allow(
    clippy::print_stdout,
    reason = "the table of expected and got is the suite's report"
)]

use causa_base::{Diagnostic, LineIndex};
use causa_ide::simulate::{Method, SimulateOptions, simulate};
use causa_ide::{AnalysisHost, Change, Flattener, FsLoader, LibraryRoots};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

const WALL_LIMIT: Duration = Duration::from_secs(10);

/// The fixture's expectation, from its first line.
#[derive(Debug)]
struct Expect {
    /// `None`: the run ends normally.
    code: Option<String>,
    line: u32,
    time: Option<f64>,
    tol: f64,
    message: String,
    rk45: bool,
}

fn expectation(text: &str) -> Result<Expect, String> {
    let head = text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("// expect: "))
        .ok_or("no `// expect:` first line")?;
    let (fields, message) = head.split_once(" message=").ok_or("no message=")?;
    let (message, rk45) = match message.split_once(" solver=") {
        Some((m, s)) => (m, s.trim() == "rk45"),
        None => (message, false),
    };
    let mut words = fields.split_whitespace();
    let code = match words.next() {
        Some("error") => Some(words.next().ok_or("no code")?.to_owned()),
        Some("ok") => None,
        other => return Err(format!("unknown kind {other:?}")),
    };
    let mut e = Expect {
        code,
        line: 0,
        time: None,
        tol: 0.0,
        message: message.to_owned(),
        rk45,
    };
    for w in words {
        let (k, v) = w.split_once('=').ok_or(format!("bad field `{w}`"))?;
        let num = || v.parse::<f64>().map_err(|_| format!("bad number `{w}`"));
        match k {
            "line" => e.line = v.parse().map_err(|_| format!("bad line `{w}`"))?,
            "time" if v == "none" => e.time = None,
            "time" => e.time = Some(num()?),
            "tol" => e.tol = num()?,
            _ => return Err(format!("unknown field `{w}`")),
        }
    }
    Ok(e)
}

/// The simulation time a diagnostic names ("… at time 0.5").
fn time_of(message: &str) -> Option<f64> {
    let (_, rest) = message.rsplit_once("at time ")?;
    let number: String = rest
        .chars()
        .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E'))
        .collect();
    number.parse().ok()
}

struct Row {
    name: String,
    gap: Option<String>,
    expected: String,
    got: String,
    pass: bool,
}

fn run_fixture(path: &Path) -> Row {
    let name = path.file_stem().unwrap().to_string_lossy().into_owned();
    let text = std::fs::read_to_string(path).expect("fixture is readable");
    let e = match expectation(&text) {
        Ok(e) => e,
        Err(why) => {
            return Row {
                name,
                gap: None,
                expected: why,
                got: String::new(),
                pass: false,
            };
        }
    };
    let expected = format!(
        "{} line {} t={} \"{}\"{}",
        e.code.as_deref().unwrap_or("ok"),
        e.line,
        e.time.map_or("-".to_owned(), |t| format!("{t}±{}", e.tol)),
        e.message,
        if e.rk45 { " (rk45)" } else { "" }
    );
    let lines = LineIndex::new(&text);
    let mut host = AnalysisHost::new(Arc::new(FsLoader), LibraryRoots::new());
    let mut change = Change::new();
    change.set_file_text(path, text.as_str());
    host.apply_change(change);
    let file = host.load_file(path).expect("overlay");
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
    let options = SimulateOptions {
        method: if e.rk45 { Method::Rk45 } else { Method::Bdf },
        wall_limit: Some(WALL_LIMIT),
        ..SimulateOptions::default()
    };
    let started = Instant::now();
    let run = simulate(&mut host, &mut flattener, Some(file), &model, &options);
    let elapsed = started.elapsed();
    let line_of = |d: &Diagnostic| {
        d.span
            .filter(|s| s.file == file)
            .map(|s| lines.line_col(s.start as usize).line + 1)
    };
    let describe = |d: &Diagnostic| {
        format!(
            "{} line {} \"{}\"",
            d.code,
            line_of(d).map_or("-".to_owned(), |l| l.to_string()),
            d.message
        )
    };
    let in_time = elapsed <= WALL_LIMIT;
    let (got, pass) = match (&e.code, &run.error) {
        (Some(code), Some((phase, d))) => {
            let t = time_of(&d.message);
            let time_ok = match (e.time, t) {
                (None, None) => true,
                (Some(want), Some(t)) => (t - want).abs() <= e.tol,
                _ => false,
            };
            let pass = d.code.as_str() == code
                && line_of(d) == Some(e.line)
                && d.message.to_lowercase().contains(&e.message.to_lowercase())
                && time_ok;
            (format!("{phase}: {}", describe(d)), pass)
        }
        (None, None) => {
            let end = run
                .result
                .as_ref()
                .and_then(|r| r.time.last().copied())
                .unwrap_or(f64::NAN);
            let note = run.diagnostics.iter().find(|d| {
                !d.is_error() && d.message.to_lowercase().contains(&e.message.to_lowercase())
            });
            let pass = run.ok()
                && e.time.is_some_and(|want| (end - want).abs() <= e.tol)
                && note.is_some_and(|d| line_of(d) == Some(e.line));
            let note = note.map_or("no note".to_owned(), describe);
            (format!("ok, ended at {end}, {note}"), pass)
        }
        (Some(_), None) => {
            let end = run
                .result
                .as_ref()
                .and_then(|r| r.time.last().copied())
                .unwrap_or(f64::NAN);
            (format!("no error (ended at {end})"), false)
        }
        (None, Some((phase, d))) => (format!("{phase}: {}", describe(d)), false),
    };
    let gap = text
        .lines()
        .nth(1)
        .and_then(|l| l.strip_prefix("// gap: "))
        .map(str::to_owned);
    Row {
        name,
        gap,
        expected,
        got: if in_time {
            got
        } else {
            format!("{got} [took {elapsed:?}]")
        },
        pass: pass && in_time,
    }
}

#[test]
fn solver_failures_are_typed_located_and_timed() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../test-fixtures/sim-fail");
    let mut fixtures: Vec<_> = std::fs::read_dir(&dir)
        .expect("fixture folder")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "mo"))
        .collect();
    fixtures.sort();
    assert!(fixtures.len() >= 25, "{} fixtures", fixtures.len());
    let only = std::env::var("SIM_FAIL_ONLY").ok();
    let rows: Vec<Row> = fixtures
        .iter()
        .filter(|p| {
            only.as_deref()
                .is_none_or(|o| p.to_string_lossy().contains(o))
        })
        .map(|p| run_fixture(p))
        .collect();
    let mut table = String::from("| model | expected | got | |\n|---|---|---|---|\n");
    for r in &rows {
        table.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            r.name,
            r.expected,
            r.got.replace('|', "/"),
            match (&r.gap, r.pass) {
                (None, true) => "pass".to_owned(),
                (None, false) => "FAIL".to_owned(),
                (Some(why), false) => format!("gap: {why}"),
                (Some(_), true) => "passes: remove its gap line".to_owned(),
            }
        ));
    }
    let passed = rows.iter().filter(|r| r.pass).count();
    let gaps = rows.iter().filter(|r| r.gap.is_some()).count();
    println!("{table}\n{passed}/{} pass, {gaps} known gaps", rows.len());
    assert!(rows.iter().all(|r| r.pass != r.gap.is_some()), "\n{table}");
}

/// The wall-time limit covers compiling the programs too: a limit that has
/// already run out stops the run before it integrates, with the wall-time
/// error at the start time (not an interpreter fallback, not a result).
#[test]
fn a_spent_wall_time_limit_stops_the_compilation() {
    let text =
        "model Decay\n  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;\nend Decay;\n";
    let path = Path::new("/virtual/Decay.mo");
    let mut host = AnalysisHost::new(Arc::new(FsLoader), LibraryRoots::new());
    let mut change = Change::new();
    change.set_file_text(path, text);
    host.apply_change(change);
    let file = host.load_file(path).expect("overlay");
    let mut flattener = Flattener::new();
    flattener.add_standalone(file);
    let options = SimulateOptions {
        wall_limit: Some(Duration::ZERO),
        ..SimulateOptions::default()
    };
    let run = simulate(&mut host, &mut flattener, Some(file), "Decay", &options);
    let (phase, d) = run.error.expect("the run stops");
    assert!(
        d.message.contains("wall-time limit"),
        "{phase}: {}",
        d.message
    );
    assert!(d.message.contains("at time 0"), "{phase}: {}", d.message);
    assert!(run.result.is_none());
}
