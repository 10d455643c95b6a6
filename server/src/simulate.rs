//! `modelica/simulate`: simulates a model of an open document in the
//! server's session and answers with the result payload the results webview
//! renders (`causa-result/1`, `webview/README.md`) plus the `--report`
//! summary. It reports `$/progress` on the client's `workDoneToken`, and a
//! `$/cancelRequest` answers at once with RequestCancelled (the run itself
//! is bounded by a wall-time limit).
//!
//! Re-use: the session's parsed files are shared through a fork of the host,
//! the flattener keeps each model's flat result while the files it read are
//! unchanged, and a request with `parameters` re-runs the last lowered model
//! of that document and model with the new values, compiling nothing
//! (`causa_ide::rerun`).
//!
//! Request: `{textDocument: {uri}, model?, start?, stop?, interval?,
//! tolerance?, parameters?: {name: value}, workDoneToken?}`.
//! Response: `{model, ok, rerun, payload | null, report, diagnostics}`.

use super::{Backend, lock, path_of};
use causa_ide::simulate::{SimulateOptions, SimulationRun};
use causa_ide::{Flattener, rerun, results};
use serde::Deserialize;
use serde_json::{Value, json};
use std::collections::{BTreeMap, HashMap};
use std::sync::{Mutex, OnceLock, PoisonError};
use std::time::{Duration, Instant};
use tower_lsp_server::jsonrpc::{Error, Result};
use tower_lsp_server::ls_types as lsp;

/// A run stops after this much wall time (a cancelled request's run too).
const WALL_LIMIT: Duration = Duration::from_secs(120);

#[derive(Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub(crate) struct SimulateParams {
    text_document: lsp::TextDocumentIdentifier,
    model: Option<String>,
    start: Option<f64>,
    stop: Option<f64>,
    interval: Option<f64>,
    tolerance: Option<f64>,
    #[serde(default)]
    parameters: BTreeMap<String, f64>,
    work_done_token: Option<lsp::ProgressToken>,
}

/// What simulation keeps between requests: its flattener and the last run
/// per document and model (for parameter re-runs).
struct Session {
    flattener: Flattener,
    last: HashMap<(String, String), std::sync::Arc<LastRun>>,
}

/// A successful run and the files (with text hashes) its flat model read.
struct LastRun {
    run: SimulationRun,
    source: Vec<(causa_base::FileId, u64)>,
}

fn session() -> &'static Mutex<Session> {
    static SESSION: OnceLock<Mutex<Session>> = OnceLock::new();
    SESSION.get_or_init(|| {
        Mutex::new(Session {
            flattener: Flattener::new(),
            last: HashMap::new(),
        })
    })
}

impl Backend {
    pub(crate) async fn simulate(&self, params: SimulateParams) -> Result<Value> {
        let progress = match params.work_done_token.clone() {
            Some(token) => Some(
                self.client
                    .progress(token, "Simulating")
                    .with_message(params.model.clone().unwrap_or_default())
                    .begin()
                    .await,
            ),
            None => None,
        };
        let state = std::sync::Arc::clone(&self.state);
        let answer =
            crate::dispatch::blocking("modelica/simulate", move || run(&state, params)).await;
        if let Some(progress) = progress {
            let message = match &answer {
                Ok(Ok(v)) if v["ok"] == json!(true) => "done".to_owned(),
                Ok(Ok(v)) => format!("failed: {}", v["report"]["error"]["message"]),
                Ok(Err(e)) => e.message.to_string(),
                Err(e) => e.message.to_string(),
            };
            progress.finish_with_message(message).await;
        }
        answer?
    }
}

fn invalid(message: impl Into<String>) -> Error {
    Error::invalid_params(message.into())
}

fn run(state: &Mutex<super::State>, params: SimulateParams) -> Result<Value> {
    let uri = params.text_document.uri.clone();
    let (mut fork, base_len, file) = {
        let mut state = lock(state);
        let file = match state.doc(&uri) {
            Some(doc) => doc.file,
            None => state
                .host
                .load_file(&path_of(&uri))
                .map_err(|e| invalid(format!("{}: {e}", uri.as_str())))?,
        };
        (state.host.fork(), state.host.db().len(), file)
    };
    // The session lock is held only to take and return the flattener and
    // the last run, so a long (or cancelled, still finishing) run does not
    // block the next request: that one starts with a fresh flattener.
    let (mut flattener, previous) = {
        let mut session = session().lock().unwrap_or_else(PoisonError::into_inner);
        let flattener = std::mem::take(&mut session.flattener);
        (flattener, session.last.clone())
    };
    if fork.db().file(file).place().is_none() {
        flattener.add_standalone(file);
    }
    let model = match params.model.clone() {
        Some(model) => model,
        None => {
            let models = causa_ide::ide::semantic::models_in_file(&fork, file);
            match models.as_slice() {
                [one] => one.name.clone(),
                [] => return Err(invalid("the document defines no model")),
                many => {
                    let names: Vec<&str> = many.iter().map(|m| m.name.as_str()).collect();
                    return Err(invalid(format!(
                        "the document defines several classes ({}): give `model`",
                        names.join(", ")
                    )));
                }
            }
        }
    };
    let key = (uri.as_str().to_owned(), model.clone());
    let t = Instant::now();
    let changes: Vec<(String, f64)> = params.parameters.into_iter().collect();
    // A re-run reuses the last lowered model when the flat model is still the
    // cached one (no file it read has changed) and the settings are the same.
    let same_settings = params.start.is_none()
        && params.stop.is_none()
        && params.interval.is_none()
        && params.tolerance.is_none();
    let mut rerun_done = false;
    let mut outcome = None;
    if !changes.is_empty()
        && same_settings
        && let Some(previous) = previous.get(&key)
        && previous.source == flattener.flatten(&mut fork, &model).files
    {
        match rerun::rerun(&previous.run, &changes) {
            Ok(run) => {
                outcome = Some(run);
                rerun_done = true;
            }
            Err(message) if message.contains("simulate the model again") => {
                return Err(invalid(message));
            }
            Err(_) => {}
        }
    }
    let run = match outcome {
        Some(run) => run,
        None => {
            let options = SimulateOptions {
                start: params.start,
                stop: params.stop,
                interval: params.interval,
                tolerance: params.tolerance,
                wall_limit: Some(WALL_LIMIT),
                ..SimulateOptions::default()
            };
            let first = causa_ide::simulate::simulate(
                &mut fork,
                &mut flattener,
                Some(file),
                &model,
                &options,
            );
            if changes.is_empty() || !first.ok() {
                first
            } else {
                // Changed parameters on a first run: compile once, then re-run.
                let again = rerun::rerun(&first, &changes).map_err(invalid)?;
                rerun_done = true;
                again
            }
        }
    };
    let flat = flattener.flatten(&mut fork, &model);
    let report = report(&run);
    let payload = run.result.as_ref().map(|result| {
        serde_json::to_value(results::payload(&run, result, &model, flat.model.as_ref()))
            .unwrap_or(Value::Null)
    });
    let diagnostics: Vec<Value> = run
        .diagnostics
        .iter()
        .filter(|d| d.is_error())
        .take(20)
        .map(|d| json!({"code": d.code.as_str(), "message": d.message}))
        .collect();
    let answer = json!({
        "model": model,
        "ok": run.ok(),
        "rerun": rerun_done,
        "seconds": t.elapsed().as_secs_f64(),
        "payload": payload,
        "report": report,
        "diagnostics": diagnostics,
    });
    // Keep what the fork loaded (library files) in the session.
    let adopted = lock(state).host.adopt_files(&fork, base_len);
    if !adopted {
        flattener.clear_cache();
    }
    let mut session = session().lock().unwrap_or_else(PoisonError::into_inner);
    session.flattener = flattener;
    if run.ok() {
        let source = flat.files.clone();
        session
            .last
            .insert(key, std::sync::Arc::new(LastRun { run, source }));
    }
    Ok(answer)
}

/// The `causa simulate --report` summary (DESIGN.md), without file
/// positions (the diagnostics carry those to the editor).
fn report(run: &SimulationRun) -> Value {
    let phases: Vec<Value> = run
        .phases
        .iter()
        .map(|p| json!({"phase": p.phase, "ok": p.ok, "seconds": p.seconds}))
        .collect();
    let mut v = json!({ "ok": run.ok(), "phases": phases });
    if let Some(s) = &run.sizes {
        v["sizes"] = json!({
            "scalar_equations": s.scalar_equations,
            "states": s.states,
            "algebraics": s.algebraics,
            "discrete": s.discrete,
            "parameters": s.parameters,
            "zero_crossings": s.zero_crossings,
        });
    }
    if let Some(s) = &run.stats {
        v["solver"] = json!({
            "method": s.method,
            "backend": s.backend,
            "steps": s.steps,
            "rhs_evals": s.rhs_evals,
            "jacobian_evals": s.jvp_evals,
            "events": s.events,
        });
    }
    if let Some((phase, d)) = &run.error {
        v["error"] = json!({"phase": phase, "code": d.code.as_str(), "message": d.message});
    }
    v
}
