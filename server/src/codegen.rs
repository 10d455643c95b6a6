//! `modelica/codegenTargets` and `modelica/codegen`: code generation for a
//! model of an open document, in the server's session (the flattener cache
//! of the semantic diagnostics is not shared; files come from a fork of the
//! host, as for `modelica/simulate`). The server renders; the client writes
//! the files into the workspace (command "Modelica: Generate code…").
//!
//! `modelica/codegenTargets`: `{}` → `[{name, description, binary}]`;
//! `binary`: the target compiles native code (an FMU's shared library).
//!
//! `modelica/codegen`: `{textDocument: {uri}, model?, target}` →
//! `{model, target, ok, files: [{name, text}], archive: {name, base64} |
//! null, diagnostics: [{code, message, severity}]}`. In an untrusted
//! workspace (Restricted Mode) a `binary` target is refused: nothing is
//! compiled.

use super::lock;
use causa_base::Diagnostic;
use causa_ide::Flattener;
use causa_ide::codegen::{self, TargetSet};
use serde::Deserialize;
use serde_json::{Value, json};
use std::sync::Mutex;
use tower_lsp_server::jsonrpc::{Error, Result};
use tower_lsp_server::ls_types as lsp;

#[derive(Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub(crate) struct CodegenParams {
    text_document: lsp::TextDocumentIdentifier,
    model: Option<String>,
    target: String,
}

/// Whether `target` compiles native code (`package = "fmu"`).
fn is_binary(set: &TargetSet, target: &str) -> bool {
    set.try_target(target)
        .and_then(|t| t.options.get("package"))
        .and_then(|v| v.as_str())
        == Some("fmu")
}

pub(crate) fn targets() -> Value {
    let set = TargetSet::builtin();
    let list: Vec<Value> = codegen::targets()
        .into_iter()
        .map(|(name, description)| {
            json!({"name": name, "description": description, "binary": is_binary(&set, &name)})
        })
        .collect();
    Value::Array(list)
}

fn invalid(message: impl Into<String>) -> Error {
    Error::invalid_params(message.into())
}

pub(crate) fn run(state: &Mutex<super::State>, params: CodegenParams) -> Result<Value> {
    let uri = params.text_document.uri.clone();
    let set = TargetSet::builtin();
    if set.try_target(&params.target).is_none() {
        let names: Vec<String> = codegen::targets().into_iter().map(|(n, _)| n).collect();
        return Err(invalid(format!(
            "unknown target `{}` (targets: {})",
            params.target,
            names.join(", ")
        )));
    }
    let super::simulate::Forked {
        host: mut fork,
        base_len,
        file,
        trusted,
        ..
    } = super::simulate::fork_with(state, &uri)?;
    if !trusted && is_binary(&set, &params.target) {
        return Err(invalid(format!(
            "target `{}` compiles native code, which Causa does not do in an untrusted workspace (Restricted Mode); trust the workspace to generate it",
            params.target
        )));
    }
    let mut flattener = Flattener::new();
    if fork.db().file(file).place().is_none() {
        flattener.add_standalone(file);
    }
    let model = super::simulate::model_of(&fork, file, params.model.clone())?;
    let Some(run) = codegen::codegen(
        &mut fork,
        &mut flattener,
        Some(file),
        &model,
        &params.target,
    ) else {
        return Err(invalid(format!("unknown target `{}`", params.target)));
    };
    let diagnostics: Vec<Value> = run
        .diagnostics
        .iter()
        .filter(|d| d.is_error() || d.severity == causa_base::Severity::Warning)
        .take(50)
        .map(|d: &Diagnostic| {
            json!({
                "code": d.code.as_str(),
                "message": d.message,
                "severity": if d.is_error() { "error" } else { "warning" },
            })
        })
        .collect();
    let mut answer = json!({
        "model": model,
        "target": params.target,
        "ok": false,
        "files": [],
        "archive": null,
        "diagnostics": diagnostics,
    });
    if let Some(files) = &run.files {
        match codegen::package(&params.target, files) {
            Some(Ok(package)) => {
                answer["archive"] = json!({"name": package.name, "base64": base64(&package.bytes)});
                answer["ok"] = json!(true);
            }
            Some(Err(message)) => {
                if let Some(d) = answer["diagnostics"].as_array_mut() {
                    d.push(json!({"code": "", "message": message, "severity": "error"}));
                }
            }
            None => {
                answer["files"] = files
                    .iter()
                    .map(|f| json!({"name": f.name, "text": f.text}))
                    .collect();
                answer["ok"] = json!(true);
            }
        }
    }
    // Keep what the fork loaded (library files) in the session.
    lock(state).host.adopt_files(&fork, base_len);
    Ok(answer)
}

/// Standard base64 with padding (RFC 4648 §4), for binary archives in JSON.
pub(crate) fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (input, expected) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), expected);
        }
    }

    #[test]
    fn fmu_targets_are_binary_and_text_targets_are_not() {
        let set = TargetSet::builtin();
        let list = targets();
        let list = list.as_array().expect("a list");
        assert!(!list.is_empty());
        for t in list {
            let name = t["name"].as_str().expect("name");
            assert_eq!(t["binary"], json!(is_binary(&set, name)));
        }
        if set.try_target("fmi2").is_some() {
            assert!(is_binary(&set, "fmi2"));
        }
        if set.try_target("sympy").is_some() {
            assert!(!is_binary(&set, "sympy"));
        }
    }
}
