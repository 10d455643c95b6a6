//! The direct parser (issue 2): `causa_lower::parse_and_lower` gives exactly
//! what `causa_syntax::parse` + `causa_lower::lower` give, the AST with
//! every span and every diagnostic, on every fixture (whole and cut short),
//! on tricky snippets, and, when `CAUSA_MSL` / `CAUSA_COMPLIANCE` are set,
//! on every MSL 4.1.0 file (all of which must take the direct path, and
//! which cut short must all fall back) and every Modelica-Compliance file.
//! Without them those tests print that they skipped and pass.
#![allow(
    clippy::disallowed_methods,
    reason = "tests read fixtures and corpora from disk"
)]

mod common;

use causa_base::FileId;
use common::{collect, msl_files};
use std::path::{Path, PathBuf};

/// Which path a text took.
#[derive(Debug, PartialEq)]
enum Route {
    Direct,
    Fallback,
}

/// Compares the two paths on `text`; `Err` says how they differ.
fn compare(text: &str) -> Result<Route, String> {
    let file = FileId(7);
    let lowered = causa_lower::parse_and_lower(file, text);
    let parse = causa_syntax::parse(file, text);
    let (ast, diagnostics) = causa_lower::lower(&parse, text);
    if lowered.ast != ast {
        let want = serde_json::to_string(&ast).unwrap_or_default();
        let got = serde_json::to_string(&lowered.ast).unwrap_or_default();
        let at = want
            .bytes()
            .zip(got.bytes())
            .position(|(a, b)| a != b)
            .unwrap_or(want.len().min(got.len()));
        let from = at.saturating_sub(150);
        return Err(format!(
            "ASTs differ at JSON byte {at}:\n  tree-sitter: {}\n  direct:      {}",
            want.get(from..(at + 150).min(want.len())).unwrap_or(""),
            got.get(from..(at + 150).min(got.len())).unwrap_or("")
        ));
    }
    if lowered.syntax_diagnostics() != parse.diagnostics.as_slice() {
        return Err(format!(
            "syntax diagnostics differ: {:?} vs {:?}",
            lowered.syntax_diagnostics(),
            parse.diagnostics
        ));
    }
    if lowered.diagnostics != diagnostics {
        return Err(format!(
            "lowering diagnostics differ: {:?} vs {:?}",
            lowered.diagnostics, diagnostics
        ));
    }
    let direct = causa_lower::direct::parse(file, text);
    match (&direct, &lowered.parse) {
        (Some(_), None) => Ok(Route::Direct),
        (None, Some(_)) => Ok(Route::Fallback),
        _ => Err("parse_and_lower and direct::parse disagree on the path".into()),
    }
}

fn read(p: &Path) -> String {
    String::from_utf8_lossy(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .into_owned()
}

/// `text` cut at `points` evenly spaced char boundaries.
fn cuts(text: &str, points: usize) -> impl Iterator<Item = &str> {
    (1..=points).map(move |k| {
        let mut cut = text.len() * k / (points + 1);
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        &text[..cut]
    })
}

#[test]
fn snippets_give_the_same_result_through_both_paths() {
    // The tree-sitter lowering of the deepest cases needs more than a test
    // thread's 2 MiB of stack in an unoptimised build.
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(snippets)
        .expect("a thread")
        .join()
        .expect("no failure");
}

fn snippets() {
    let deep = |n: usize| {
        format!(
            "model M Real x = {}1{}; end M;",
            "(".repeat(n),
            ")".repeat(n)
        )
    };
    let sum = |n: usize| format!("model M Real x = 1{}; end M;", "+1".repeat(n));
    let arrays = |n: usize| {
        format!(
            "model M Real x = {}1{}; end M;",
            "{".repeat(n),
            "}".repeat(n)
        )
    };
    let classes = |n: usize| {
        let mut s = String::new();
        for i in 0..n {
            s.push_str(&format!("model M{i} "));
        }
        for i in (0..n).rev() {
            s.push_str(&format!("end M{i}; "));
        }
        s
    };
    let mut cases: Vec<(String, Option<Route>)> = vec![
        (String::new(), Some(Route::Direct)),
        ("   \n\t ".into(), Some(Route::Direct)),
        ("// only a comment\n".into(), Some(Route::Direct)),
        (
            "/* c */ model A end A; // after\n\n".into(),
            Some(Route::Direct),
        ),
        (
            "\u{feff}within P;\r\nmodel A\r\nend A;\r\n".into(),
            Some(Route::Direct),
        ),
        (
            "within;\nfinal model A end A;\nrecord B end B;".into(),
            Some(Route::Direct),
        ),
        (
            "model 'a b' Real 'x\\'y' = 1; end 'a b';".into(),
            Some(Route::Direct),
        ),
        (
            "model A parameter Real x[:, 2] = [1, 2; 3, 4] \"d\" + \"e\" annotation(a = 1); \
             Real y = x[end, 1] + x[1:end, :] * 2.5e-3 ^ 2 - 1; end A;"
                .into(),
            Some(Route::Direct),
        ),
        (
            "model A Real x = 2.*y; Real z = 1.e3 .+ 1E+2 .* 3. ./ 4 .^ 5; end A;".into(),
            Some(Route::Direct),
        ),
        (
            "package P import A.B.*; import A. *; import A.{B, C}; import D = A.B; \
             import A.B \"d\"; end P;"
                .into(),
            Some(Route::Direct),
        ),
        (
            "model A extends B(redeclare package M = C.D \"d\", final x(start = 1) = 2, \
             each y = break, break z, break connect(a.b, c[1].d), replaceable model Q = R \
             constrainedby S(t = 1)) annotation(x = 1); end A;"
                .into(),
            Some(Route::Direct),
        ),
        (
            "partial model A replaceable Real x constrainedby Real(start = 1) \"c\" \
             annotation(b = 2); redeclare final inner outer replaceable package M = N; \
             encapsulated operator record R end R; expandable connector C end C; \
             pure function f input Real u; output Real y; algorithm y := u; end f; \
             impure operator function g end g; operator '+' end '+'; \
             model extends B(x = 1) \"doc\" end B; type E = enumeration(a \"x\", b); \
             type F = enumeration(:); type G = enumeration(); type D = der(f, x, y) \"d\"; \
             type T = input Real[3](unit = \"m\") \"t\"; \
             flow Real f; stream Real s; discrete input Real d; constant output Real c; \
             Real q if b > 1 \"cond\"; end A;"
                .into(),
            Some(Route::Direct),
        ),
        (
            "model A equation x = if a then 1 elseif b then 2 else 3; der(x) = -x; \
             initial() = y; connect(a, b) \"c\" annotation(Line()); \
             f(x, y = 2); (a, b) = g(1); \
             for i in 1:n, j loop x[i] = j; end for; \
             if a then x = 1; elseif b then x = 2; else x = 3; end if; \
             when initial() then reinit(x, 1); elsewhen {a, b} then y = pre(y); end when; \
             initial equation x = 0; equation y = not a and b or c < d; end A;"
                .into(),
            None,
        ),
        (
            "function f input Real x; output Real y; protected Real z; algorithm \
             (y, , z) := g(x); (, ) := h(); y := sum(i for i in 1:3); \
             z := {i * j for i in 1:2, j in 1:3}; f(function k(a = 1), b = 2); \
             while x > 0 loop x := x - 1; break; end while; return; \
             if a then y := 1; elseif b then else y := 3; end if; \
             for i loop end for; when a then y := 1; elsewhen b then end when; \
             y := (1).a + (a, b)[1] + ({1}) + (); \
             external \"C\" y = ext(x, 2) annotation(Library = \"m\"); \
             annotation(Inline = true); end f;"
                .into(),
            Some(Route::Direct),
        ),
        (
            "function f external \"C\"; end f; function g external; end g; \
             function h external ext(); end h; function k external \"C\" a.b[1] = e(x); end k;"
                .into(),
            Some(Route::Direct),
        ),
        // Things the lowering reports: the direct parser falls back.
        ("model A end B;".into(), Some(Route::Fallback)),
        (
            "model A Integer i = 99999999999999999999999; end A;".into(),
            Some(Route::Fallback),
        ),
        (
            "model A Real r = 1e999; end A;".into(),
            Some(Route::Fallback),
        ),
        (
            "model A String s = \"\\q\"; end A;".into(),
            Some(Route::Fallback),
        ),
        ("model 'a\\q' end 'a\\q';".into(), Some(Route::Fallback)),
        // Syntax errors of every sort.
        ("model A Real x = ; end A;".into(), Some(Route::Fallback)),
        (
            "model A Real x = 2*-y; end A;".into(),
            Some(Route::Fallback),
        ),
        (
            "model A Real x = a^b^c; end A;".into(),
            Some(Route::Fallback),
        ),
        (
            "model A Real x = a < b < c; end A;".into(),
            Some(Route::Fallback),
        ),
        ("model A Real x = {}; end A;".into(), Some(Route::Fallback)),
        (
            "model A Real equation; end A;".into(),
            Some(Route::Fallback),
        ),
        (
            "model A \"unterminated end A;".into(),
            Some(Route::Fallback),
        ),
        (
            "model A /* unterminated end A;".into(),
            Some(Route::Fallback),
        ),
        (
            "model A Real x = f(a = 1, 2); end A;".into(),
            Some(Route::Fallback),
        ),
        (
            "model A Real x = f(a, b for i in 1:2); end A;".into(),
            Some(Route::Fallback),
        ),
        ("model A Real ä; end A;".into(), Some(Route::Fallback)),
        ("model A Real x\u{0}; end A;".into(), Some(Route::Fallback)),
        (
            "model A equation end = 1; end A;".into(),
            Some(Route::Fallback),
        ),
        ("model A ''; end A;".into(), Some(Route::Fallback)),
        ("model A".into(), Some(Route::Fallback)),
    ];
    // Nesting around the lowering's limit (EP006) and past the direct
    // parser's own recursion limit.
    for n in [
        10, 70, 79, 80, 81, 150, 199, 200, 201, 398, 399, 400, 401, 1000,
    ] {
        cases.push((deep(n), None));
        cases.push((sum(n), None));
        cases.push((arrays(n), None));
        cases.push((classes(n), None));
    }
    let mut failures = Vec::new();
    for (text, want) in &cases {
        match compare(text) {
            Ok(path) => {
                if let Some(want) = want
                    && path != *want
                {
                    failures.push(format!("{text:?}: took {path:?}, not {want:?}"));
                }
            }
            Err(e) => failures.push(format!("{text:?}: {e}")),
        }
    }
    // The deep cases the direct parser reads must include the long sums
    // up to the lowering's limit.
    assert_eq!(compare(&sum(398)), Ok(Route::Direct));
    assert_eq!(compare(&sum(399)), Ok(Route::Fallback));
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn fixtures_give_the_same_result_through_both_paths() {
    let mut files = Vec::new();
    collect(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../test-fixtures"),
        &mut files,
    );
    assert!(files.len() > 100, "only {} fixtures", files.len());
    let mut failures = Vec::new();
    let (mut direct, mut total) = (0, 0);
    for path in &files {
        let text = read(path);
        for (k, t) in std::iter::once(text.as_str())
            .chain(cuts(&text, 20))
            .enumerate()
        {
            total += 1;
            match compare(t) {
                Ok(Route::Direct) => direct += 1,
                Ok(Route::Fallback) => {}
                Err(e) => failures.push(format!("{} (cut {k}): {e}", path.display())),
            }
        }
    }
    eprintln!("fixtures: {direct} of {total} texts took the direct path");
    assert!(
        failures.is_empty(),
        "{} differ:\n{}",
        failures.len(),
        failures[..failures.len().min(10)].join("\n\n")
    );
}

#[test]
fn every_msl_file_takes_the_direct_path_with_the_same_result() {
    let Some(files) = msl_files() else { return };
    let mut failures = Vec::new();
    let mut fallbacks = Vec::new();
    for (path, text) in &files {
        match compare(text) {
            Ok(Route::Direct) => {}
            Ok(Route::Fallback) => fallbacks.push(path.display().to_string()),
            Err(e) => failures.push(format!("{}: {e}", path.display())),
        }
    }
    eprintln!(
        "MSL: {} of {} files took the direct path",
        files.len() - fallbacks.len() - failures.len(),
        files.len()
    );
    assert!(
        failures.is_empty(),
        "{} files differ:\n{}",
        failures.len(),
        failures[..failures.len().min(10)].join("\n\n")
    );
    assert!(
        fallbacks.is_empty(),
        "{} MSL files fell back:\n{}",
        fallbacks.len(),
        fallbacks[..fallbacks.len().min(30)].join("\n")
    );
}

#[test]
fn truncated_msl_files_give_the_same_result_through_both_paths() {
    let Some(files) = msl_files() else { return };
    let mut failures = Vec::new();
    let (mut direct, mut total) = (0, 0);
    for (path, text) in &files {
        for (k, t) in cuts(text, 10).enumerate() {
            total += 1;
            match compare(t) {
                Ok(Route::Direct) => direct += 1,
                Ok(Route::Fallback) => {}
                Err(e) => failures.push(format!("{} (cut {k}): {e}", path.display())),
            }
        }
    }
    // A cut text is direct only when it is complete (a cut after the last
    // class's `;`, in trailing comments or whitespace).
    eprintln!("truncated MSL: {direct} of {total} cut texts took the direct path");
    assert!(
        failures.is_empty(),
        "{} cut texts differ:\n{}",
        failures.len(),
        failures[..failures.len().min(10)].join("\n\n")
    );
}

#[test]
fn every_compliance_file_gives_the_same_result_through_both_paths() {
    let Some(root) = std::env::var_os("CAUSA_COMPLIANCE").map(PathBuf::from) else {
        eprintln!(
            "skipped: set CAUSA_COMPLIANCE to the Modelica-Compliance suite to run this test"
        );
        return;
    };
    let mut files = Vec::new();
    collect(&root, &mut files);
    assert!(
        files.len() > 500,
        "CAUSA_COMPLIANCE holds only {} files",
        files.len()
    );
    let mut failures = Vec::new();
    let mut direct = 0;
    for path in &files {
        match compare(&read(path)) {
            Ok(Route::Direct) => direct += 1,
            Ok(Route::Fallback) => {}
            Err(e) => failures.push(format!("{}: {e}", path.display())),
        }
    }
    eprintln!(
        "compliance: {direct} of {} files took the direct path, {} fell back",
        files.len(),
        files.len() - direct - failures.len()
    );
    assert!(
        failures.is_empty(),
        "{} files differ:\n{}",
        failures.len(),
        failures[..failures.len().min(10)].join("\n\n")
    );
}
