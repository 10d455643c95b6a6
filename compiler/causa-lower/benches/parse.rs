//! Parse + lower throughput over a Modelica library tree, on one thread.
//!
//! ```text
//! cargo bench -p causa-lower --bench parse -- [ROOT] [--repeat N] [--json OUT]
//!     [--incremental FILE] [--incremental-only]
//! ```
//!
//! ROOT defaults to `$CAUSA_MSL`; the file set is every `*.mo` under
//! `ROOT/Modelica`, `ROOT/ModelicaServices` and `ROOT/Complex.mo` (the MSL
//! acceptance set of issue 2), or every `*.mo` under ROOT when those are
//! absent. All texts are read before timing. `--incremental FILE` also times
//! one-character edits + incremental reparse in FILE (default: the largest).
#![allow(
    clippy::disallowed_methods,
    reason = "a benchmark reads its corpus from disk"
)]
#![allow(clippy::print_stdout, reason = "a benchmark prints its figures")]

use causa_base::FileId;

// The same allocator as the `causa` binary, so the figures are the CLI's.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;
use causa_syntax::TextEdit;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.filter_map(Result::ok).map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect(&p, out);
        } else if p.extension().is_some_and(|e| e == "mo") {
            out.push(p);
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let mut root: Option<PathBuf> = None;
    let mut repeat = 5usize;
    let mut json: Option<PathBuf> = None;
    let mut incremental: Option<PathBuf> = None;
    let mut skip_full = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--repeat" => repeat = args.next().and_then(|s| s.parse().ok()).unwrap_or(5),
            "--json" => json = args.next().map(PathBuf::from),
            "--incremental" => incremental = args.next().map(PathBuf::from),
            "--incremental-only" => skip_full = true,
            _ => root = Some(PathBuf::from(a)),
        }
    }
    let Some(root) = root.or_else(|| std::env::var_os("CAUSA_MSL").map(PathBuf::from)) else {
        println!("parse bench: skipped, give a library ROOT or set CAUSA_MSL");
        return;
    };
    let mut files = Vec::new();
    let msl_parts = ["Modelica", "ModelicaServices"];
    if root.join("Modelica").is_dir() {
        for part in msl_parts {
            collect(&root.join(part), &mut files);
        }
        if root.join("Complex.mo").is_file() {
            files.push(root.join("Complex.mo"));
        }
    } else {
        collect(&root, &mut files);
    }
    let texts: Vec<String> = files
        .iter()
        .map(|p| String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned())
        .collect();
    let bytes: usize = texts.iter().map(String::len).sum();
    let mb = bytes as f64 / 1e6;

    let mut parse_only = Vec::new();
    let mut parse_lower = Vec::new();
    let mut lower_only = Vec::new();
    let mut diagnostics = 0;
    for _ in 0..if skip_full { 0 } else { repeat } {
        let t = Instant::now();
        for (i, text) in texts.iter().enumerate() {
            std::hint::black_box(causa_syntax::parse(FileId(i as u32), text));
        }
        parse_only.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        diagnostics = 0;
        for (i, text) in texts.iter().enumerate() {
            let p = causa_syntax::parse(FileId(i as u32), text);
            let (ast, d) = causa_lower::lower(&p, text);
            diagnostics += p.diagnostics.len() + d.len();
            std::hint::black_box(ast);
        }
        parse_lower.push(t.elapsed().as_secs_f64());
        let parses: Vec<_> = texts
            .iter()
            .enumerate()
            .map(|(i, text)| causa_syntax::parse(FileId(i as u32), text))
            .collect();
        let t = Instant::now();
        for (p, text) in parses.iter().zip(&texts) {
            std::hint::black_box(causa_lower::lower(p, text));
        }
        lower_only.push(t.elapsed().as_secs_f64());
    }
    let (p, pl, lo) = if skip_full {
        (f64::NAN, f64::NAN, f64::NAN)
    } else {
        (
            median(&mut parse_only),
            median(&mut parse_lower),
            median(&mut lower_only),
        )
    };
    println!(
        "files {}  MB {:.3}  diagnostics {}",
        files.len(),
        mb,
        diagnostics
    );
    println!("parse        median {:.3} s  {:.1} MB/s", p, mb / p);
    println!("parse+lower  median {:.3} s  {:.1} MB/s", pl, mb / pl);
    println!("lower alone  median {:.3} s  {:.1} MB/s", lo, mb / lo);

    // Incremental reparse after a one-character edit.
    let target = incremental.unwrap_or_else(|| {
        let (i, _) = texts
            .iter()
            .enumerate()
            .max_by_key(|(_, t)| t.len())
            .expect("at least one file");
        files[i].clone()
    });
    let text = String::from_utf8_lossy(&std::fs::read(&target).unwrap_or_default()).into_owned();
    let base = causa_syntax::parse(FileId(0), &text);
    // Two kinds of one-character edit at 200 evenly spaced offsets: typing
    // over a character with one of the same class (digit for digit, letter
    // for letter: the file stays valid), and inserting a space (which often
    // splits a token and makes the file invalid, so error recovery runs).
    let n_edits = 200;
    let mut results = Vec::new();
    for kind in ["retype", "insert-space"] {
        let mut times = Vec::new();
        for k in 0..n_edits {
            let mut at = text.len() * (k + 1) / (n_edits + 1);
            while !text.is_char_boundary(at) {
                at += 1;
            }
            let edit = if kind == "retype" {
                let c = text[at..].chars().next().unwrap_or(' ');
                let replacement = if c.is_ascii_digit() {
                    if c == '1' { "2" } else { "1" }
                } else if c.is_ascii_alphabetic() {
                    if c == 'x' { "y" } else { "x" }
                } else {
                    c.encode_utf8(&mut [0; 4]).to_string().leak()
                };
                TextEdit {
                    start: at,
                    old_end: at + c.len_utf8(),
                    new_text: replacement.into(),
                }
            } else {
                TextEdit {
                    start: at,
                    old_end: at,
                    new_text: " ".into(),
                }
            };
            let mut tree = base.clone();
            let t = Instant::now();
            let new_text = tree.edit(&text, &edit);
            let reparsed = tree.reparse(&new_text);
            times.push(t.elapsed().as_secs_f64());
            std::hint::black_box(reparsed);
        }
        let med = median(&mut times);
        let max = times.iter().copied().fold(0.0, f64::max);
        println!(
            "incremental  {kind:<12} {} ({:.0} KB): median {:.3} ms, max {:.3} ms over {} edits",
            target.display(),
            text.len() as f64 / 1e3,
            med * 1e3,
            max * 1e3,
            n_edits
        );
        results
            .push(serde_json::json!({"kind": kind, "median_ms": med * 1e3, "max_ms": max * 1e3}));
    }
    if let Some(out) = json {
        let v = serde_json::json!({
            "files": files.len(), "bytes": bytes, "diagnostics": diagnostics,
            "parse_seconds": p, "parse_mb_per_s": mb / p,
            "parse_lower_seconds": pl, "parse_lower_mb_per_s": mb / pl,
            "lower_seconds": lo,
            "incremental_file": target.display().to_string(),
            "incremental": results,
        });
        if let Err(e) = std::fs::write(&out, serde_json::to_string_pretty(&v).unwrap_or_default()) {
            eprintln!("parse bench: cannot write {}: {e}", out.display());
        }
    }
}
