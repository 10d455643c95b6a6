//! End-to-end tests of the `causa` binary: exit codes, the human and JSON
//! diagnostic formats, and library checks. Paths are relative to the
//! repository root, which is where the binary runs.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn causa(args: &[&str]) -> Output {
    causa_with_env(args, None)
}

fn causa_with_env(args: &[&str], modelicapath: Option<&Path>) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_causa"));
    command
        .args(args)
        .current_dir(repo_root())
        .env_remove("MODELICAPATH")
        .env_remove("NO_COLOR");
    if let Some(path) = modelicapath {
        command.env("MODELICAPATH", path);
    }
    let output = command.output().expect("causa runs");
    assert!(
        output.stdout.is_empty(),
        "check prints nothing on stdout, got: {}",
        String::from_utf8_lossy(&output.stdout)
    );
    output
}

fn code(output: &Output) -> i32 {
    output.status.code().expect("exit code")
}

fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).expect("stderr is UTF-8")
}

/// Every stderr line as a JSON object, checking the documented keys.
fn json_lines(output: &Output) -> Vec<Value> {
    let keys = [
        "code",
        "severity",
        "message",
        "file",
        "line",
        "column",
        "end_line",
        "end_column",
        "labels",
        "hints",
    ];
    stderr(output)
        .lines()
        .map(|line| {
            let value: Value = serde_json::from_str(line).expect("each line is JSON");
            let object = value.as_object().expect("each line is an object");
            let mut found: Vec<&str> = object.keys().map(String::as_str).collect();
            let mut expected = keys.to_vec();
            found.sort_unstable();
            expected.sort_unstable();
            assert_eq!(found, expected, "keys of {line}");
            assert!(value["labels"].is_array() && value["hints"].is_array());
            assert!(
                ["error", "warning", "info"]
                    .contains(&value["severity"].as_str().expect("severity"))
            );
            value
        })
        .collect()
}

#[test]
fn a_clean_file_exits_0_with_a_summary() {
    let output = causa(&["check", "test-fixtures/cli/ok.mo"]);
    assert_eq!(code(&output), 0, "{}", stderr(&output));
    assert_eq!(stderr(&output), "checked 1 file: 0 errors, 0 warnings\n");
}

#[test]
fn human_diagnostics_look_like_rustc() {
    let output = causa(&["check", "test-fixtures/cli/not-utf8.mo"]);
    assert_eq!(code(&output), 1);
    let text = stderr(&output);
    for expected in [
        "error[EP005]: file is not valid UTF-8\n",
        " --> test-fixtures/cli/not-utf8.mo:1:18\n",
        "1 | model Latin1 \"caf\u{fffd} au lait\"\n",
        "  |                  ^\n",
        "  = help: 1 invalid byte sequence was replaced with U+FFFD",
        "checked 1 file: 1 error, 0 warnings\n",
    ] {
        assert!(text.contains(expected), "missing {expected:?} in:\n{text}");
    }
}

#[test]
fn json_diagnostics_are_one_object_per_line() {
    let output = causa(&["check", "--format", "json", "test-fixtures/cli/not-utf8.mo"]);
    assert_eq!(code(&output), 1);
    let lines = json_lines(&output);
    assert_eq!(lines.len(), 1, "no summary line in JSON mode");
    let d = &lines[0];
    assert_eq!(d["code"], "EP005");
    assert_eq!(d["severity"], "error");
    assert_eq!(d["file"], "test-fixtures/cli/not-utf8.mo");
    assert_eq!(
        (d["line"].as_u64(), d["column"].as_u64()),
        (Some(1), Some(18))
    );
    assert_eq!(
        (d["end_line"].as_u64(), d["end_column"].as_u64()),
        (Some(1), Some(19))
    );
    assert_eq!(d["hints"].as_array().map(Vec::len), Some(1));
}

#[test]
fn an_unreadable_file_is_an_io_error() {
    let output = causa(&["check", "--format", "json", "test-fixtures/cli/absent.mo"]);
    assert_eq!(code(&output), 2);
    let lines = json_lines(&output);
    assert_eq!(lines.len(), 1);
    assert_eq!(lines[0]["code"], "EL001");
    assert_eq!(lines[0]["file"], "test-fixtures/cli/absent.mo");
    assert!(lines[0]["line"].is_null());

    let human = causa(&["check", "test-fixtures/cli/absent.mo"]);
    assert_eq!(code(&human), 2);
    assert!(stderr(&human).starts_with("error[EL001]: cannot read `test-fixtures/cli/absent.mo`"));
}

#[test]
fn syntax_errors_are_reported_with_their_lines() {
    // syntax-error.mo lacks a `;` on line 2 and an expression on line 4.
    let output = causa(&[
        "check",
        "--format",
        "json",
        "test-fixtures/cli/syntax-error.mo",
    ]);
    let lines = json_lines(&output);
    let errors: Vec<&Value> = lines.iter().filter(|d| d["severity"] == "error").collect();
    assert_eq!(code(&output), 1, "{}", stderr(&output));
    assert!(!errors.is_empty());
    for error in &errors {
        assert!(
            error["code"].as_str().is_some_and(|c| c.starts_with("EP")),
            "{error}"
        );
        assert_eq!(error["file"], "test-fixtures/cli/syntax-error.mo");
        let line = error["line"].as_u64().expect("line");
        assert!(line == 2 || line == 4, "{error}");
    }
}

#[test]
fn lib_without_files_checks_every_file_of_the_library() {
    let output = causa(&["check", "--lib", "test-fixtures/lib/MiniLib"]);
    assert_eq!(
        code(&output),
        0,
        "warnings do not fail: {}",
        stderr(&output)
    );
    let text = stderr(&output);
    assert!(
        text.contains("warning[WL001]: package.order names `Missing`"),
        "{text}"
    );
    assert!(
        text.contains(" --> test-fixtures/lib/MiniLib/package.order:3:1\n"),
        "{text}"
    );
    assert!(
        text.ends_with("checked 6 files: 0 errors, 1 warning\n"),
        "{text}"
    );

    let json = causa(&[
        "check",
        "--format",
        "json",
        "--lib",
        "test-fixtures/lib/MiniLib",
    ]);
    let lines = json_lines(&json);
    assert_eq!(lines.len(), 1);
    assert_eq!(lines[0]["code"], "WL001");
    assert_eq!(
        (
            lines[0]["end_line"].as_u64(),
            lines[0]["end_column"].as_u64()
        ),
        (Some(3), Some(8))
    );
}

#[test]
fn a_model_is_found_in_the_library_roots() {
    let output = causa(&[
        "check",
        "--lib",
        "test-fixtures/lib",
        "--model",
        "MiniLib.Sub.A",
    ]);
    assert_eq!(code(&output), 0, "{}", stderr(&output));
    // MiniLib/package.mo, MiniLib/Sub/package.mo, MiniLib/Sub/A.mo.
    assert_eq!(stderr(&output), "checked 3 files: 0 errors, 0 warnings\n");
}

#[test]
fn a_model_defined_in_a_file_needs_no_library() {
    let output = causa(&["check", "test-fixtures/cli/ok.mo", "--model", "Ok"]);
    assert_eq!(code(&output), 0, "{}", stderr(&output));
    assert_eq!(stderr(&output), "checked 1 file: 0 errors, 0 warnings\n");

    let missing = causa(&["check", "test-fixtures/cli/ok.mo", "--model", "NotOk"]);
    assert_eq!(code(&missing), 2);
    let text = stderr(&missing);
    // The file's own result is still printed before the usage error.
    assert!(
        text.starts_with("checked 1 file: 0 errors, 0 warnings\n"),
        "{text}"
    );
    assert!(text.contains("cannot find model `NotOk`"), "{text}");
}

#[test]
fn modelicapath_is_a_library_root() {
    let root = repo_root().join("test-fixtures/lib");
    let output = causa_with_env(&["check", "--model", "Versioned.Util"], Some(&root));
    assert_eq!(code(&output), 0, "{}", stderr(&output));
    assert_eq!(stderr(&output), "checked 2 files: 0 errors, 0 warnings\n");

    let without = causa(&["check", "--model", "Versioned.Util"]);
    assert_eq!(code(&without), 2);
}

#[test]
fn an_unknown_model_is_a_usage_error() {
    let output = causa(&[
        "check",
        "--lib",
        "test-fixtures/lib",
        "--model",
        "Nowhere.M",
    ]);
    assert_eq!(code(&output), 2);
    assert!(
        stderr(&output).contains("cannot find model `Nowhere.M`"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn later_stages_say_they_are_not_implemented() {
    for stage in ["dae", "solve"] {
        let output = causa(&["check", "--stage", stage, "test-fixtures/cli/ok.mo"]);
        assert_eq!(code(&output), 2, "--stage {stage}");
        assert!(
            stderr(&output).contains("not implemented yet in this build"),
            "{}",
            stderr(&output)
        );
    }
    let parse = causa(&["check", "--stage", "parse", "test-fixtures/cli/ok.mo"]);
    assert_eq!(code(&parse), 0);
    let flatten = causa(&[
        "check",
        "--stage",
        "flatten",
        "test-fixtures/flatten/errors.mo",
        "--model",
        "Top",
    ]);
    assert_eq!(code(&flatten), 1, "{}", stderr(&flatten));
    let flatten = causa(&[
        "check",
        "--stage",
        "flatten",
        "test-fixtures/flatten/connect-flow-sum.mo",
        "--model",
        "Circuit",
    ]);
    assert_eq!(code(&flatten), 0, "{}", stderr(&flatten));
}

#[test]
fn usage_errors_exit_2() {
    for args in [
        &["check"][..],
        &["check", "--format", "xml", "test-fixtures/cli/ok.mo"],
        &["check", "--lib", "test-fixtures/no-such-dir"],
        &["simulate"],
        &[],
    ] {
        let output = causa(args);
        assert_eq!(code(&output), 2, "causa {args:?}: {}", stderr(&output));
    }
}
