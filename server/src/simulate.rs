//! `modelica/simulate`: simulates a model of an open document in the
//! server's session and answers with the result payload the results webview
//! renders (`causa-result/1`, `webview/README.md`) plus the `--report`
//! summary. It reports `$/progress` on the client's `workDoneToken`, and a
//! `$/cancelRequest` answers at once with RequestCancelled and stops the
//! run: the simulator checks a cancellation flag at every step and Newton
//! iteration (beside its wall-time limit).
//!
//! Re-use: the session's parsed files are shared through a fork of the host,
//! the flattener keeps each model's flat result while the files it read are
//! unchanged, and a request with `parameters` re-runs the last lowered model
//! of that document and model with the new values, compiling nothing
//! (`causa_ide::rerun`). A request without, while the files are unchanged,
//! re-runs that model too, with the parameter values of its compile (no
//! DAE, Solver IR or code is built again).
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
use std::sync::atomic::{AtomicBool, Ordering};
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
    /// The parameter values of the compile this run descends from (a
    /// parameter re-run changes `run`'s): a plain "Simulate" of an
    /// unchanged model re-runs the compiled model with these.
    compiled_values: Vec<(String, f64)>,
    /// Whether the compile used the experiment's settings (none given in
    /// the request); only then can a plain "Simulate" reuse it.
    experiment_settings: bool,
}

/// The changes that bring `run`'s parameters back to `compiled` values.
fn back_to_compiled(run: &SimulationRun, compiled: &[(String, f64)]) -> Vec<(String, f64)> {
    compiled
        .iter()
        .filter(|(name, value)| {
            run.parameters
                .iter()
                .find(|(n, _)| n == name)
                .is_none_or(|(_, now)| now.to_bits() != value.to_bits())
        })
        .cloned()
        .collect()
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
        // Dropped when tower-lsp drops this future on `$/cancelRequest`
        // (or when it finishes): the run stops at its next step.
        let cancel = CancelOnDrop::default();
        let flag = std::sync::Arc::clone(&cancel.0);
        let answer =
            crate::dispatch::blocking("modelica/simulate", move || run(&state, params, flag)).await;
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

/// Sets its flag when dropped.
#[derive(Default)]
struct CancelOnDrop(std::sync::Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// The model to work on: `model`, else the document's only model.
pub(crate) fn model_of(
    host: &causa_ide::AnalysisHost,
    file: causa_base::FileId,
    model: Option<String>,
) -> Result<String> {
    if let Some(model) = model {
        return Ok(model);
    }
    let models = causa_ide::ide::semantic::models_in_file(host, file);
    match models.as_slice() {
        [one] => Ok(one.name.clone()),
        [] => Err(invalid("the document defines no model")),
        many => {
            let names: Vec<&str> = many.iter().map(|m| m.name.as_str()).collect();
            Err(invalid(format!(
                "the document defines several classes ({}): give `model`",
                names.join(", ")
            )))
        }
    }
}

/// The first external function (other than `external "builtin"`, MLS
/// 12.9) the flat model calls that is defined in a file under one of
/// `workspace` (user code, as opposed to the configured libraries).
fn workspace_external(
    host: &mut causa_ide::AnalysisHost,
    flattener: &mut Flattener,
    model: &str,
    workspace: &[std::path::PathBuf],
) -> Option<String> {
    let flat = flattener.flatten(host, model);
    let flat_model = flat.model.as_ref()?;
    flat_model
        .functions
        .iter()
        .filter(|f| {
            f.external
                .as_ref()
                .is_some_and(|e| e.language.as_deref() != Some("builtin"))
        })
        .find(|f| {
            let path = host.db().path(f.span.file);
            // Editor buffers without a file (`untitled:`) are user code too.
            !path.is_absolute() || workspace.iter().any(|dir| path.starts_with(dir))
        })
        .map(|f| f.name.clone())
}

fn invalid(message: impl Into<String>) -> Error {
    Error::invalid_params(message.into())
}

/// A fork of the session, taken under the lock, with `uri`'s file
/// registered (its editor buffer, or read from disk).
pub(crate) struct Forked {
    pub host: causa_ide::AnalysisHost,
    /// The number of files before the request (files it loads past this
    /// are handed back to the session).
    pub base_len: usize,
    pub file: causa_base::FileId,
    pub trusted: bool,
    pub roots: Vec<std::path::PathBuf>,
}

pub(crate) fn fork_with(state: &Mutex<super::State>, uri: &lsp::Uri) -> Result<Forked> {
    super::sync_documents(state, super::Sync::All);
    let mut state = lock(state);
    state.sync(super::Sync::All);
    let file = match state.doc(uri) {
        Some(doc) => doc.file,
        None => state
            .host
            .load_file(&path_of(uri))
            .map_err(|e| invalid(format!("{}: {e}", uri.as_str())))?,
    };
    Ok(Forked {
        host: state.host.fork(),
        base_len: state.host.db().len(),
        file,
        trusted: state.trusted,
        roots: state.workspace_dirs.clone(),
    })
}

fn run(
    state: &Mutex<super::State>,
    params: SimulateParams,
    cancel: std::sync::Arc<AtomicBool>,
) -> Result<Value> {
    let uri = params.text_document.uri.clone();
    let Forked {
        host: mut fork,
        base_len,
        file,
        trusted,
        roots,
    } = fork_with(state, &uri)?;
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
    let model = model_of(&fork, file, params.model.clone())?;
    if !trusted
        && let Some(function) = workspace_external(&mut fork, &mut flattener, &model, &roots)
    {
        return Err(invalid(format!(
            "`{model}` calls the external function `{function}` of the workspace, which Causa does not compile or load in an untrusted workspace (Restricted Mode); trust the workspace to simulate it"
        )));
    }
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
    let mut compiled_values = None;
    let mut experiment_settings = same_settings;
    // Without changes, an unchanged model is not compiled again either: the
    // last compile's model runs with its own parameter values (when that
    // compile used the experiment's settings, as a plain run asks).
    let plain = changes.is_empty();
    if same_settings
        && let Some(previous) = previous.get(&key)
        && (!plain || previous.experiment_settings)
        && previous.source == flattener.flatten(&mut fork, &model).files
    {
        let applied = if plain {
            back_to_compiled(&previous.run, &previous.compiled_values)
        } else {
            changes.clone()
        };
        match rerun::rerun_cancellable(&previous.run, &applied, Some(cancel.clone())) {
            Ok(run) => {
                outcome = Some(run);
                rerun_done = true;
                compiled_values = Some(previous.compiled_values.clone());
                experiment_settings = previous.experiment_settings;
            }
            Err(message) if !plain && message.contains("simulate the model again") => {
                return Err(invalid(message));
            }
            // A plain run whose values cannot be restored this way (or a
            // re-run that failed) compiles again.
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
                cancel: Some(cancel.clone()),
                ..SimulateOptions::default()
            };
            let first = causa_ide::simulate::simulate(
                &mut fork,
                &mut flattener,
                Some(file),
                &model,
                &options,
            );
            compiled_values = Some(first.parameters.clone());
            if changes.is_empty() || !first.ok() {
                first
            } else {
                // Changed parameters on a first run: compile once, then re-run.
                let again = rerun::rerun_cancellable(&first, &changes, Some(cancel.clone()))
                    .map_err(invalid)?;
                rerun_done = true;
                again
            }
        }
    };
    let flat = flattener.flatten(&mut fork, &model);
    let report = run.summary_json();
    let payload = run.result.as_ref().map(|result| {
        let mut payload =
            serde_json::to_value(results::payload(&run, result, &model, flat.model.as_ref()))
                .unwrap_or(Value::Null);
        omit_alias_series(&mut payload);
        payload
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
        session.last.insert(
            key,
            std::sync::Arc::new(LastRun {
                run,
                source,
                compiled_values: compiled_values.unwrap_or_default(),
                experiment_settings,
            }),
        );
    }
    Ok(answer)
}

/// Leaves out of the payload's `signals` the series of each `alias`
/// variable whose `alias_of` series is there: the view rebuilds it (negated
/// when `negated`; `webview/README.md`). An MSL example's aliases are about
/// a third of its series, and the client decodes the whole answer before
/// the first plot.
fn omit_alias_series(payload: &mut Value) {
    let aliases: HashMap<String, String> = payload["variables"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|v| {
            Some((
                v["name"].as_str()?.to_owned(),
                v["alias_of"].as_str()?.to_owned(),
            ))
        })
        .collect();
    // Only an alias of a series that stays (not of another alias).
    let omitted: Vec<String> = aliases
        .iter()
        .filter(|(name, of)| {
            name != of
                && !aliases.contains_key(*of)
                && payload["signals"].get(of.as_str()).is_some()
        })
        .map(|(name, _)| name.clone())
        .collect();
    if let Some(signals) = payload["signals"].as_object_mut() {
        for name in omitted {
            signals.remove(&name);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alias_series_are_left_out_when_their_target_stays() {
        let mut payload = json!({
            "signals": {"c.i": [1.0, 2.0], "c.n.i": [-1.0, -2.0], "c.p.i": [1.0, 2.0], "a.b": [1.0, 2.0], "x": [3.0, 4.0]},
            "variables": [
                {"name": "c.i", "kind": "algebraic"},
                {"name": "c.n.i", "kind": "alias", "alias_of": "c.i", "negated": true},
                {"name": "c.p.i", "kind": "alias", "alias_of": "c.i"},
                {"name": "a.b", "kind": "alias", "alias_of": "c.p.i"},
                {"name": "x", "kind": "alias", "alias_of": "gone"},
            ],
        });
        omit_alias_series(&mut payload);
        let kept: Vec<&String> = payload["signals"]
            .as_object()
            .map(|s| s.keys().collect())
            .unwrap_or_default();
        // An alias of an alias, and one whose target has no series, stay.
        assert_eq!(kept, ["a.b", "c.i", "x"]);
    }
}
