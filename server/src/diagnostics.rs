//! Diagnostics on every change, in two phases per revision:
//!
//! 1. *Syntax* (parse, lowering, library placement), from a snapshot,
//!    published as soon as they are known, together with the previous
//!    semantic results of a document that still parses cleanly.
//! 2. *Semantic*: the models of each open document are flattened
//!    (`causa_ide::ide::semantic`: unknown names, type errors, the
//!    balanced-model check) on a fork of the session, so the session lock
//!    is not held while the flattener runs and requests keep being
//!    answered. Files the fork loaded are adopted by the session
//!    afterwards.
//!
//! Each edit bumps the revision: a run checks it before each phase (the
//! semantic phase after the debounce delay), between models and at each
//! class the flattener loads (so a stale flattening stops midway), and
//! drops results that a newer revision overtook. While requests are being
//! answered the semantic phase pauses at those points: on a busy machine
//! requests never queue behind flattening.

use crate::convert;
use crate::dispatch;
use crate::server::{State, lock};
use causa_base::{Diagnostic, FileId, Severity};
use causa_ide::ide::semantic;
use causa_ide::{AnalysisHost, Flattener};
use ropey::Rope;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;
use tower_lsp_server::Client;
use tower_lsp_server::ls_types as lsp;

/// At most this many models of one file are flattened per change.
const MAX_MODELS_PER_FILE: usize = 8;

/// What the diagnostics runs share with the server.
#[derive(Clone)]
pub(crate) struct Diagnostics {
    pub client: Client,
    pub state: Arc<Mutex<State>>,
    /// Bumped by every edit; a run for an older value is stale.
    pub revision: Arc<AtomicU64>,
    /// Only the semantic phase uses it; one run at a time.
    pub flattener: Arc<Mutex<Flattener>>,
    /// Requests being answered now; the semantic phase pauses for them.
    pub requests: Arc<AtomicUsize>,
}

/// The longest the semantic phase pauses for requests at one point.
const MAX_PAUSE: Duration = Duration::from_secs(2);

struct DocSnapshot {
    uri: lsp::Uri,
    file: FileId,
    version: i32,
    rope: Rope,
}

impl Diagnostics {
    fn stale(&self, revision: u64) -> bool {
        self.revision.load(Ordering::SeqCst) != revision
    }

    /// Asked by the syntax phase before it parses and by the semantic phase
    /// between models and at each class the flattener loads: waits while
    /// requests are being answered (they get the CPU first), then says
    /// whether a newer edit made the run stale.
    fn interrupted(&self, revision: u64) -> bool {
        let started = std::time::Instant::now();
        while self.requests.load(Ordering::SeqCst) > 0
            && !self.stale(revision)
            && started.elapsed() < MAX_PAUSE
        {
            std::thread::sleep(Duration::from_millis(1));
        }
        self.stale(revision)
    }

    /// Starts a run for every open document. The syntax phase starts at
    /// once (the edit was parsed already; it only lowers and converts);
    /// the semantic phase waits `delay` more without a newer edit, so a
    /// burst of keystrokes flattens once.
    pub fn schedule(&self, delay: Duration) {
        let revision = self.revision.fetch_add(1, Ordering::SeqCst) + 1;
        let this = self.clone();
        tokio::spawn(async move {
            // Let the edits already queued behind this one arrive first.
            tokio::task::yield_now().await;
            if this.stale(revision) {
                return;
            }
            let Some(syntax) = this.syntax_phase(revision).await else {
                return;
            };
            tokio::time::sleep(delay).await;
            this.semantic_phase(revision, syntax).await;
        });
    }

    async fn log_error(&self, message: impl std::fmt::Display) {
        self.client
            .log_message(lsp::MessageType::ERROR, message)
            .await;
    }

    /// Computes and publishes the syntax diagnostics; returns them per
    /// document for the semantic phase.
    async fn syntax_phase(
        &self,
        revision: u64,
    ) -> Option<Vec<(DocSnapshot, Vec<lsp::Diagnostic>, bool)>> {
        let this = self.clone();
        let computed = dispatch::blocking("diagnostics", move || {
            // Requests first: they reparse and lower what this run would
            // (and share it), and a burst of edits before them makes this
            // run stale anyway.
            if this.interrupted(revision) {
                return None;
            }
            // Reparse what the edits left (without the lock), then take a
            // snapshot: the lock is released before the compiler runs. A
            // document edited since is left to the newer run.
            crate::server::sync_documents(&this.state, crate::server::Sync::AllUnlessSuperseded);
            let (analysis, docs) = {
                let state = lock(&this.state);
                if this.stale(revision) || state.docs.values().any(|doc| doc.is_dirty()) {
                    return None;
                }
                let docs: Vec<DocSnapshot> = state
                    .docs
                    .iter()
                    .map(|(uri, doc)| DocSnapshot {
                        uri: uri.clone(),
                        file: doc.file,
                        version: doc.version,
                        rope: doc.rope.clone(),
                    })
                    .collect();
                (state.host.analysis(), docs)
            };
            Some(
                docs.into_iter()
                    .map(|doc| {
                        let diagnostics = analysis.diagnostics(doc.file);
                        let clean = !diagnostics.iter().any(Diagnostic::is_error);
                        let converted =
                            to_lsp(analysis.db(), doc.file, &doc.uri, &doc.rope, &diagnostics);
                        (doc, converted, clean)
                    })
                    .collect::<Vec<_>>(),
            )
        })
        .await;
        let computed = match computed {
            Ok(Some(computed)) => computed,
            Ok(None) => return None,
            Err(error) => {
                self.log_error(error.message).await;
                return None;
            }
        };
        if self.stale(revision) {
            return None;
        }
        let to_publish: Vec<_> = {
            let mut state = lock(&self.state);
            computed
                .iter()
                .filter_map(|(doc, syntax, clean)| {
                    let mut all = syntax.clone();
                    if *clean {
                        all.extend(state.semantic.get(&doc.uri).into_iter().flatten().cloned());
                    } else {
                        state.semantic.remove(&doc.uri);
                    }
                    state.publishable(&doc.uri, doc.version, all)
                })
                .collect()
        };
        self.publish(to_publish).await;
        Some(computed)
    }

    async fn semantic_phase(
        &self,
        revision: u64,
        syntax: Vec<(DocSnapshot, Vec<lsp::Diagnostic>, bool)>,
    ) {
        if self.stale(revision) || !syntax.iter().any(|(_, _, clean)| *clean) {
            return;
        }
        let (fork, base_len) = {
            let state = lock(&self.state);
            (state.host.fork(), state.host.db().len())
        };
        let this = self.clone();
        let computed = dispatch::blocking("semantic diagnostics", move || {
            let mut fork = fork;
            let mut flattener = this
                .flattener
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            let cancelled = || this.interrupted(revision);
            let mut out = Vec::new();
            for (doc, syntax, clean) in syntax {
                if !clean {
                    continue;
                }
                let Some(results) = semantic::check_file(
                    &mut fork,
                    &mut flattener,
                    doc.file,
                    MAX_MODELS_PER_FILE,
                    &cancelled,
                ) else {
                    break;
                };
                let converted = semantic_to_lsp(&fork, &doc, &results);
                out.push((doc, syntax, converted));
            }
            // Keep what the fork loaded; when the session registered files
            // meanwhile, the fork's file ids mean nothing there.
            let adopted = lock(&this.state).host.adopt_files(&fork, base_len);
            if !adopted {
                flattener.clear_cache();
            }
            out
        })
        .await;
        let computed = match computed {
            Ok(computed) => computed,
            Err(error) => {
                self.log_error(error.message).await;
                return;
            }
        };
        if self.stale(revision) {
            return;
        }
        let to_publish: Vec<_> = {
            let mut state = lock(&self.state);
            computed
                .into_iter()
                .filter_map(|(doc, mut syntax, semantic)| {
                    state.semantic.insert(doc.uri.clone(), semantic.clone());
                    syntax.extend(semantic);
                    state.publishable(&doc.uri, doc.version, syntax)
                })
                .collect()
        };
        self.publish(to_publish).await;
    }

    async fn publish(&self, items: Vec<(lsp::Uri, i32, Vec<lsp::Diagnostic>)>) {
        for (uri, version, diagnostics) in items {
            self.client
                .publish_diagnostics(uri, diagnostics, Some(version))
                .await;
        }
    }
}

impl State {
    /// `Some` when `diagnostics` should be published for `uri` at
    /// `version`: the document is still at that version and they differ
    /// from what was last published.
    fn publishable(
        &mut self,
        uri: &lsp::Uri,
        version: i32,
        diagnostics: Vec<lsp::Diagnostic>,
    ) -> Option<(lsp::Uri, i32, Vec<lsp::Diagnostic>)> {
        let current = self.docs.get(uri).map(|doc| doc.version);
        if current != Some(version) || self.published.get(uri) == Some(&diagnostics) {
            return None;
        }
        self.published.insert(uri.clone(), diagnostics.clone());
        Some((uri.clone(), version, diagnostics))
    }
}

fn severity(severity: Severity) -> lsp::DiagnosticSeverity {
    match severity {
        Severity::Error => lsp::DiagnosticSeverity::ERROR,
        Severity::Warning => lsp::DiagnosticSeverity::WARNING,
        Severity::Info => lsp::DiagnosticSeverity::INFORMATION,
    }
}

fn message_with_hints(d: &Diagnostic) -> String {
    let mut message = d.message.clone();
    for hint in &d.hints {
        message.push_str("\nhint: ");
        message.push_str(hint);
    }
    message
}

/// Diagnostics of the document `file` (shown at `rope`); labels in other
/// files are left out.
pub(crate) fn to_lsp(
    db: &causa_ide::SourceDb,
    file: FileId,
    uri: &lsp::Uri,
    rope: &Rope,
    diagnostics: &[Diagnostic],
) -> Vec<lsp::Diagnostic> {
    let _ = db;
    diagnostics
        .iter()
        .map(|d| {
            let range = d
                .span
                .filter(|span| span.file == file)
                .map_or_else(lsp::Range::default, |span| {
                    convert::span_to_range(rope, span)
                });
            let related: Vec<lsp::DiagnosticRelatedInformation> = d
                .labels
                .iter()
                .filter(|label| label.span.file == file)
                .map(|label| lsp::DiagnosticRelatedInformation {
                    location: lsp::Location::new(
                        uri.clone(),
                        convert::span_to_range(rope, label.span),
                    ),
                    message: label.message.clone(),
                })
                .collect();
            lsp::Diagnostic {
                range,
                severity: Some(severity(d.severity)),
                code: Some(lsp::NumberOrString::String(d.code.as_str().to_owned())),
                source: Some("causa".to_owned()),
                message: message_with_hints(d),
                related_information: (!related.is_empty()).then_some(related),
                ..lsp::Diagnostic::default()
            }
        })
        .collect()
}

/// The flattener's diagnostics for one document. One in another file (a
/// library class the model uses) is shown on the model's name, with the
/// place it points at as related information; one on a whole class (the
/// balance check) is shown on the class name.
fn semantic_to_lsp(
    host: &AnalysisHost,
    doc: &DocSnapshot,
    results: &[semantic::ModelDiagnostics],
) -> Vec<lsp::Diagnostic> {
    let mut ropes: HashMap<FileId, Rope> = HashMap::new();
    let mut out: Vec<lsp::Diagnostic> = Vec::new();
    for result in results {
        let name_range = convert::span_to_range(&doc.rope, result.model.name_span);
        for d in &result.diagnostics {
            let mut converted = to_lsp(
                host.db(),
                doc.file,
                &doc.uri,
                &doc.rope,
                std::slice::from_ref(d),
            )
            .pop()
            .unwrap_or_default();
            match d.span {
                Some(span) if span.file == doc.file => {
                    if span == result.model.class_span {
                        converted.range = name_range;
                    }
                }
                Some(span) => {
                    let rope = ropes
                        .entry(span.file)
                        .or_insert_with(|| Rope::from_str(host.db().text(span.file)));
                    let range = convert::span_to_range(rope, span);
                    let path = host.db().path(span.file);
                    converted.range = name_range;
                    converted.message = format!(
                        "in {}:{}: {}",
                        path.file_name().map_or_else(
                            || path.display().to_string(),
                            |n| n.to_string_lossy().into_owned()
                        ),
                        range.start.line + 1,
                        converted.message
                    );
                    if let Some(uri) = lsp::Uri::from_file_path(path) {
                        converted.related_information =
                            Some(vec![lsp::DiagnosticRelatedInformation {
                                location: lsp::Location::new(uri, range),
                                message: d.message.clone(),
                            }]);
                    }
                }
                None => converted.range = name_range,
            }
            if !out.contains(&converted) {
                out.push(converted);
            }
        }
    }
    out
}
