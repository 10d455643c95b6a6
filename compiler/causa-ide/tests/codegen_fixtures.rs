//! Code generation fixtures: every `test-fixtures/codegen/*.mo` is rendered
//! through every built-in target. The output (the generated files, or the
//! diagnostics of a target that refuses the model) is snapshotted for
//! review; the generated code itself is proven by its consumers in
//! `tests/codegen/` (pytest with CasADi, SymPy, JAX).
#![allow(clippy::disallowed_methods, reason = "tests read fixtures from disk")]

use causa_base::{Diagnostic, LineIndex};
use causa_ide::codegen::{codegen, targets};
use causa_ide::{AnalysisHost, Change, Flattener, FsLoader, LibraryRoots};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn fixtures() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../test-fixtures/codegen");
    let mut list: Vec<_> = std::fs::read_dir(&dir)
        .expect("fixture folder")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "mo"))
        .collect();
    list.sort();
    list
}

fn verbatim(name: &str) -> bool {
    (name.starts_with("sources/fmi") && name.ends_with(".h"))
        || name.starts_with("documentation/licenses/")
}

/// The html target inlines uPlot (`templates/html/vendor/`): its text is
/// named, not repeated.
fn elide_vendored(text: &str) -> std::borrow::Cow<'_, str> {
    let Some(start) = text.find("/*! uPlot") else {
        return text.into();
    };
    let end = text[start..]
        .find("</script>")
        .map_or(text.len(), |i| start + i);
    format!(
        "{}/*! uPlot (vendored, {} bytes) */\n{}",
        &text[..start],
        end - start,
        &text[end..]
    )
    .into()
}

/// Generates `target` for the fixture: the files, or the diagnostics as
/// `code line:col-line:col message` lines.
fn render(path: &Path, target: &str) -> Result<String, (String, Vec<Diagnostic>)> {
    let text = std::fs::read_to_string(path).expect("fixture is readable");
    let mut host = AnalysisHost::new(Arc::new(FsLoader), LibraryRoots::new());
    let name = "fixture.mo";
    let mut change = Change::new();
    change.set_file_text(name, text.as_str());
    host.apply_change(change);
    let file = host.load_file(name.as_ref()).expect("overlay");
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
    let run = codegen(&mut host, &mut flattener, Some(file), &model, target).expect("a target");
    match run.files {
        Some(files) => {
            let mut out = String::new();
            for f in files {
                // The FMI headers and their license are copied verbatim
                // from the standard: named, not repeated.
                if verbatim(&f.name) {
                    let _ = writeln!(
                        out,
                        "──── {} (verbatim, {} bytes) ────",
                        f.name,
                        f.text.len()
                    );
                    continue;
                }
                let _ = writeln!(out, "──── {} ────", f.name);
                out.push_str(&elide_vendored(&f.text));
            }
            Ok(out)
        }
        None => {
            let index = LineIndex::new(&text);
            let mut out = String::new();
            for d in &run.diagnostics {
                let at = d.span.map(|s| {
                    let (a, b) = (
                        index.line_col(s.start as usize),
                        index.line_col(s.end as usize),
                    );
                    format!("{}:{}-{}:{}", a.line + 1, a.col + 1, b.line + 1, b.col + 1)
                });
                let _ = writeln!(out, "{} {} {}", d.code, at.unwrap_or_default(), d.message);
            }
            Err((out, run.diagnostics))
        }
    }
}

#[test]
fn codegen_snapshots() {
    let list = fixtures();
    assert!(list.len() >= 3, "{list:?}");
    for path in list {
        let stem = path.file_stem().and_then(|s| s.to_str()).expect("a name");
        for (target, _) in targets() {
            let out = match render(&path, &target) {
                Ok(text) => text,
                Err((diagnostics, _)) => format!("refused:\n{diagnostics}"),
            };
            insta::assert_snapshot!(format!("{stem}.{target}"), out);
        }
    }
}

fn codes_of(path: &str, target: &str) -> Vec<&'static str> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../test-fixtures/codegen")
        .join(path);
    match render(&p, target) {
        Ok(_) => Vec::new(),
        Err((_, ds)) => ds.iter().map(|d| d.code.as_str()).collect(),
    }
}

#[test]
fn targets_without_events_refuse_when_equations() {
    // BouncingBall has `when h < 0 then reinit(v, ...)`: the targets
    // without events refuse it naming the feature (EC001); the zero
    // crossing is refused too. The Python targets (context 1.8: the event
    // iteration `update`), CasADi and Base Modelica express it; onnx
    // (session 20) its right-hand side at a point, the discretes an input.
    let codes = codes_of("BouncingBall.mo", "julia-mtk");
    assert!(codes.contains(&"EC001"), "julia-mtk: {codes:?}");
    for target in [
        "casadi-mx",
        "casadi-sx",
        "jax",
        "sympy",
        "base-modelica",
        "fmi2",
        "fmi3",
        "embedded-c",
        "js",
        "html",
        "dae-modelica",
        "onnx",
    ] {
        assert_eq!(
            codes_of("BouncingBall.mo", target),
            Vec::<&str>::new(),
            "{target}"
        );
    }
}

#[test]
fn python_targets_express_discretes_and_samples() {
    // Thermostat (a Boolean discrete equation with pre, an Integer counted
    // in a `when`), SampledPI and SampledHold (`sample` time events, pre of
    // an algebraic): the Python targets take the discretes as an argument
    // and emit the event iteration (context 1.8); onnx (session 20) takes
    // them as its input d.
    for fixture in ["Thermostat.mo", "SampledPI.mo", "SampledHold.mo"] {
        for target in ["casadi-mx", "casadi-sx", "jax", "sympy", "onnx"] {
            assert_eq!(
                codes_of(fixture, target),
                Vec::<&str>::new(),
                "{fixture} {target}"
            );
        }
    }
}

#[test]
fn every_target_solves_algebraic_loops() {
    // Every target solves the loop by Newton's method (jax in
    // lax.custom_root, sympy on its lambdified residual; context 1.8; onnx
    // in an ONNX Loop, session 20).
    for target in [
        "onnx",
        "casadi-mx",
        "casadi-sx",
        "jax",
        "sympy",
        "base-modelica",
        "julia-mtk",
        "js",
        "html",
        "embedded-c",
        "fmi2",
        "fmi3",
    ] {
        assert_eq!(
            codes_of("AlgebraicLoop.mo", target),
            Vec::<&str>::new(),
            "{target}"
        );
    }
}

#[test]
fn targets_without_compiled_functions_refuse_one_naming_it() {
    // `cbrtNewton`'s while loop runs on a state, so the DAE keeps it as a
    // compiled function: js and html run its body (template context 1.7
    // `functions`), the C targets (session 20: embedded-c, fmi2, fmi3,
    // templates/embedded-c/functions.jinja) compile it, the Modelica
    // targets print it as a Modelica function per output, onnx inlines
    // it (session 21, causa-codegen onnx.rs), jax (session 21,
    // function_py.rs) runs it as a lax.while_loop; every other target
    // (casadi and sympy graphs cannot loop a run-time number of times)
    // refuses the model (EC001) naming the function, and writes nothing.
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../test-fixtures/sim/function-while-newton.mo");
    for (target, _) in targets() {
        let rendered = render(&p, &target);
        let printed = match target.as_str() {
            "js" | "html" => Some("function _f0("),
            "embedded-c" | "fmi2" | "fmi3" => Some("static int causa_f0_all("),
            "base-modelica" | "dae-modelica" => Some("function 'FunctionWhileNewton.cbrtNewton@1'"),
            // Session 21: inlined, its while loop an ONNX Loop.
            "onnx" => Some(" = Loop <body = "),
            "jax" => Some("_fn.while_loop(_wc"),
            _ => None,
        };
        if let Some(printed) = printed {
            let text = rendered.unwrap_or_else(|(d, _)| panic!("{target}: {d}"));
            assert!(text.contains(printed), "{target}");
            continue;
        }
        let Err((text, diagnostics)) = rendered else {
            panic!("{target} generated code for a model with a compiled function");
        };
        assert!(
            diagnostics
                .iter()
                .any(|d| d.code.as_str() == "EC001" && d.message.contains("cbrtNewton")),
            "{target}: {text}"
        );
    }
}

#[test]
fn targets_without_tables_refuse_them() {
    // Tables.mo reads CombiTimeTable, CombiTable1D and CombiTable2D
    // objects: js and html (context 1.7 `tables`), since session 19 the C
    // targets (embedded-c, fmi2, fmi3: templates/embedded-c/tables.jinja)
    // and since session 20 the Python targets (casadi-mx, casadi-sx,
    // sympy, jax: templates/casadi-mx/tables.jinja) and since session 21
    // onnx (constants of the graph, causa-codegen onnx.rs) run the
    // lookups; the others refuse the feature (EC001), not an expression
    // (EC003).
    for (target, _) in targets() {
        let codes = codes_of("Tables.mo", &target);
        if [
            "js",
            "html",
            "embedded-c",
            "fmi2",
            "fmi3",
            "casadi-mx",
            "casadi-sx",
            "sympy",
            "jax",
            "onnx",
        ]
        .iter()
        .any(|t| target == *t)
        {
            assert_eq!(codes, Vec::<&str>::new(), "{target}");
        } else {
            assert!(codes.contains(&"EC001"), "{target}: {codes:?}");
            assert!(!codes.contains(&"EC003"), "{target}: {codes:?}");
        }
    }
}

/// `native_rhs` on a `test-fixtures/sim/` model.
fn native_rhs_of(
    fixture: &str,
    points: &[causa_ide::codegen::Point],
) -> Result<causa_ide::codegen::NativeRhs, Vec<Diagnostic>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../test-fixtures/sim")
        .join(fixture);
    let text = std::fs::read_to_string(path).expect("fixture is readable");
    let mut host = AnalysisHost::new(Arc::new(FsLoader), LibraryRoots::new());
    let mut change = Change::new();
    change.set_file_text("fixture.mo", text.as_str());
    host.apply_change(change);
    let file = host.load_file("fixture.mo".as_ref()).expect("overlay");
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
    causa_ide::codegen::native_rhs(&mut host, &mut flattener, Some(file), &model, points)
}

fn point(time: f64, values: &[(&str, f64)]) -> causa_ide::codegen::Point {
    causa_ide::codegen::Point {
        time,
        values: values.iter().map(|(n, v)| ((*n).to_owned(), *v)).collect(),
    }
}

#[test]
fn native_rhs_solves_a_multiple_root_and_points_on_unselected_states() {
    // DerExpression: index reduction of y = x^2 selects y as the state,
    // x is solved from it (an implicit block), der(y) = 2 x der(x) = -2 x^2.
    let points = [
        // The start point y = 0: x = 0 is a double root of y = x^2.
        point(0.0, &[]),
        // The source's state x (no state after index reduction) frees y.
        point(0.3, &[("x", 0.7)]),
        // The selected state y: x from its start value 1, the root 0.5.
        point(0.2, &[("y", 0.25)]),
    ];
    let rhs = native_rhs_of("der-expression.mo", &points)
        .map_err(|d| format!("{d:?}"))
        .unwrap();
    assert_eq!(rhs.states, ["y"]);
    let expected = [0.0, -0.98, -0.5];
    for (got, want) in rhs.xdot.iter().zip(expected) {
        assert!(
            (got[0] - want).abs() <= 1e-12,
            "{:?} vs {expected:?}",
            rhs.xdot
        );
    }
    // x and y both given: no state left for x to fix.
    let both = native_rhs_of(
        "der-expression.mo",
        &[point(0.0, &[("x", 0.7), ("y", 0.49)])],
    );
    let message = both.err().map(|d| d[0].message.clone()).unwrap_or_default();
    assert!(
        message.contains("`x`") && message.contains("`y`"),
        "{message}"
    );
    // A name the model does not have.
    let none = native_rhs_of("der-expression.mo", &[point(0.0, &[("q", 1.0)])]);
    let message = none.err().map(|d| d[0].message.clone()).unwrap_or_default();
    assert_eq!(message, "`q` is not a state, input or parameter");
}
