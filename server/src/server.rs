//! The `LanguageServer` implementation: state, text sync, diagnostics, and
//! the feature handlers (which call `causa_ide::ide` and convert).

use crate::config::{self, Settings};
use crate::diagnostics::Diagnostics;
use crate::dispatch;
use crate::document::Document;
use crate::features;
use crate::navigation;
use causa_base::FileId;
use causa_ide::{AnalysisHost, Change, Flattener, FsLoader, LibraryRoots};
use ropey::Rope;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;
use tower_lsp_server::jsonrpc::Result;
use tower_lsp_server::ls_types as lsp;
use tower_lsp_server::{Client, LanguageServer, LspService, Server};

// `modelica/simulate` lives in server/src/simulate.rs, a child of this
// module so it can use the state.
#[path = "codegen.rs"]
mod codegen;
#[path = "simulate.rs"]
mod simulate;

/// Milliseconds between the last edit and the diagnostics run.
const DEFAULT_DIAGNOSTICS_DELAY_MS: u64 = 20;

/// Runs the server on stdin/stdout until the client exits.
pub fn run_stdio() -> std::process::ExitCode {
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(runtime) => runtime,
        Err(error) => {
            eprintln!("causa lsp: cannot start the async runtime: {error}");
            return std::process::ExitCode::from(2);
        }
    };
    runtime.block_on(async {
        let (service, socket) = LspService::build(Backend::new)
            .custom_method("modelica/simulate", Backend::simulate)
            .custom_method("modelica/codegen", Backend::codegen)
            .custom_method("modelica/codegenTargets", Backend::codegen_targets)
            .finish();
        // Malformed frames are answered by the guard, never seen by
        // tower-lsp (which would stop reading at the first one).
        crate::transport::serve_guarded(
            tokio::io::stdin(),
            tokio::io::stdout(),
            |input, output| Server::new(input, output, socket).serve(service),
        )
        .await;
    });
    // The stdin reader thread may still be blocked on a read; don't wait.
    runtime.shutdown_background();
    std::process::ExitCode::SUCCESS
}

pub(crate) struct State {
    pub host: AnalysisHost,
    pub docs: HashMap<lsp::Uri, Document>,
    pub settings: Settings,
    pub workspace_dirs: Vec<PathBuf>,
    /// What was last published per document, to skip identical updates.
    pub published: HashMap<lsp::Uri, Vec<lsp::Diagnostic>>,
    /// The last semantic diagnostics per document.
    pub semantic: HashMap<lsp::Uri, Vec<lsp::Diagnostic>>,
    /// False when the client said the workspace is not trusted
    /// (`initializationOptions.trusted`, VS Code's Restricted Mode): then
    /// no external code of the workspace is simulated and no native code
    /// is compiled (DESIGN.md, Trust). Never changed by settings.
    pub trusted: bool,
    /// The client registers file watchers dynamically.
    pub watch_files: bool,
}

/// One lock per document for [`sync_documents`], so two readers never
/// reparse the same edits twice (the second finds them done), while a
/// reader of one document never waits for the reparse of another.
static SYNCING: Mutex<Option<HashMap<lsp::Uri, Arc<Mutex<()>>>>> = Mutex::new(None);

fn sync_lock(uri: &lsp::Uri) -> Arc<Mutex<()>> {
    let mut locks = SYNCING.lock().unwrap_or_else(PoisonError::into_inner);
    let locks = locks.get_or_insert_with(HashMap::new);
    // Closed documents' locks go when nobody holds them.
    if locks.len() > 64 {
        locks.retain(|_, lock| Arc::strong_count(lock) > 1);
    }
    Arc::clone(locks.entry(uri.clone()).or_default())
}

/// Which documents a reader brings up to date.
#[derive(Clone, Copy)]
pub(crate) enum Sync<'a> {
    /// Every edited document (features that read several, such as
    /// references, rename and workspace symbols).
    All,
    /// Only this one: a request about one document does not reparse the
    /// others (they stay at their last parse in its snapshot).
    Only(&'a lsp::Uri),
    /// Every edited document, giving up on one as soon as a newer edit of
    /// it arrives (the background diagnostics run, whose result would be
    /// dropped).
    AllUnlessSuperseded,
}

/// Brings the session up to the open buffers: documents edited since the
/// last call are reparsed (once, however many edits arrived) and handed to
/// the host. The reparse runs on copies, without the state lock, so
/// `didChange` (which only edits ropes) never waits for a parse; a copy is
/// installed only if no newer edit arrived meanwhile (else the next call
/// parses again, from the edited tree). Runs on the blocking pool.
pub(crate) fn sync_documents(state: &Mutex<State>, which: Sync<'_>) {
    let dirty: Vec<lsp::Uri> = {
        let state = lock(state);
        match which {
            Sync::Only(uri) => state
                .docs
                .get(uri)
                .filter(|doc| doc.is_dirty())
                .map(|_| uri.clone())
                .into_iter()
                .collect(),
            Sync::All | Sync::AllUnlessSuperseded => state
                .docs
                .iter()
                .filter(|(_, doc)| doc.is_dirty())
                .map(|(uri, _)| uri.clone())
                .collect(),
        }
    };
    for uri in dirty {
        let one = sync_lock(&uri);
        let _one_at_a_time = one.lock().unwrap_or_else(PoisonError::into_inner);
        // Taken after the lock: a reader that held it may have synced it.
        let Some(mut copy) = lock(state).docs.get(&uri).filter(|d| d.is_dirty()).cloned() else {
            continue;
        };
        match which {
            Sync::AllUnlessSuperseded => {
                if copy.sync_until(&copy.superseded()).is_none() {
                    continue;
                }
            }
            Sync::All | Sync::Only(_) => {
                copy.sync();
            }
        }
        let synced = copy;
        let mut state = lock(state);
        if let Some(doc) = state.docs.get_mut(&uri)
            && doc.version == synced.version
            && doc.is_dirty()
        {
            let mut change = Change::new();
            change.set_file_text_parsed(
                synced.path.clone(),
                Arc::clone(&synced.text),
                synced.parse.clone(),
            );
            *doc = synced;
            state.host.apply_change(change);
        }
    }
}

impl State {
    /// Brings the session up to the open buffers under the lock (see
    /// [`sync_documents`], which callers run first so this finds nothing
    /// to do unless an edit arrived in between).
    pub fn sync(&mut self, which: Sync<'_>) {
        let mut change = Change::new();
        for (uri, doc) in &mut self.docs {
            if let Sync::Only(only) = which
                && only != uri
            {
                continue;
            }
            if doc.sync() {
                change.set_file_text_parsed(
                    doc.path.clone(),
                    Arc::clone(&doc.text),
                    doc.parse.clone(),
                );
            }
        }
        self.host.apply_change(change);
    }

    /// A copy for one request, which it may change (library files it
    /// loads) without holding the lock; see [`Backend::with_state`]. For a
    /// request about one document, the others are seen as the session
    /// holds them (their last parse, with the rope of that text).
    fn snapshot(&self, which: Sync<'_>) -> State {
        let docs = self
            .docs
            .iter()
            .map(|(uri, doc)| {
                let mut doc = doc.clone();
                if let Sync::Only(only) = which
                    && only != uri
                    && doc.is_dirty()
                {
                    doc.rope = doc.synced_rope.clone();
                }
                (uri.clone(), doc)
            })
            .collect();
        State {
            host: self.host.fork(),
            docs,
            settings: self.settings.clone(),
            workspace_dirs: self.workspace_dirs.clone(),
            published: HashMap::new(),
            semantic: HashMap::new(),
            trusted: self.trusted,
            watch_files: self.watch_files,
        }
    }

    pub fn doc(&self, uri: &lsp::Uri) -> Option<&Document> {
        self.docs.get(uri)
    }

    /// The URI of a file: the open document's, else a `file:` URI.
    pub fn uri_of(&self, file: FileId) -> Option<lsp::Uri> {
        if let Some((uri, _)) = self.docs.iter().find(|(_, doc)| doc.file == file) {
            return Some(uri.clone());
        }
        lsp::Uri::from_file_path(self.host.db().path(file))
    }

    /// The rope of a file: the open document's, else built from its text.
    pub fn rope_of(&self, file: FileId) -> Rope {
        match self.docs.values().find(|doc| doc.file == file) {
            Some(doc) => doc.rope.clone(),
            None => Rope::from_str(self.host.db().text(file)),
        }
    }
}

pub(crate) struct Backend {
    client: Client,
    state: Arc<Mutex<State>>,
    diagnostics: Diagnostics,
}

pub(crate) fn lock(state: &Mutex<State>) -> MutexGuard<'_, State> {
    // A panic while holding the lock is caught at the handler edge; the
    // state is still usable.
    state.lock().unwrap_or_else(PoisonError::into_inner)
}

fn path_of(uri: &lsp::Uri) -> PathBuf {
    match uri.to_file_path() {
        Some(path) => path.into_owned(),
        // `untitled:` buffers and other schemes: a path no disk file has.
        None => PathBuf::from(uri.as_str()),
    }
}

impl Backend {
    fn new(client: Client) -> Backend {
        let host = AnalysisHost::new(Arc::new(FsLoader), LibraryRoots::new());
        let state = Arc::new(Mutex::new(State {
            host,
            docs: HashMap::new(),
            settings: Settings::default(),
            workspace_dirs: Vec::new(),
            published: HashMap::new(),
            semantic: HashMap::new(),
            trusted: true,
            watch_files: false,
        }));
        let diagnostics = Diagnostics {
            client: client.clone(),
            state: Arc::clone(&state),
            revision: Arc::new(AtomicU64::new(0)),
            flattener: Arc::new(Mutex::new(Flattener::new())),
            requests: Arc::new(AtomicUsize::new(0)),
        };
        Backend {
            client,
            state,
            diagnostics,
        }
    }

    async fn codegen(&self, params: codegen::CodegenParams) -> Result<serde_json::Value> {
        let state = Arc::clone(&self.state);
        let _answering = Answering::new(&self.diagnostics.requests);
        dispatch::blocking("modelica/codegen", move || codegen::run(&state, params)).await?
    }

    async fn codegen_targets(&self, _: serde_json::Value) -> Result<serde_json::Value> {
        dispatch::blocking("modelica/codegenTargets", codegen::targets).await
    }

    /// Asks the client to send `workspace/didChangeWatchedFiles` for
    /// Modelica files and `package.order` files changed outside the editor.
    async fn watch_files(&self) {
        let watchers: Vec<lsp::FileSystemWatcher> = ["**/*.mo", "**/package.order"]
            .into_iter()
            .map(|glob| lsp::FileSystemWatcher {
                glob_pattern: lsp::GlobPattern::String(glob.to_owned()),
                kind: None,
            })
            .collect();
        let options = lsp::DidChangeWatchedFilesRegistrationOptions { watchers };
        let registration = lsp::Registration {
            id: "causa-watched-files".to_owned(),
            method: "workspace/didChangeWatchedFiles".to_owned(),
            register_options: serde_json::to_value(options).ok(),
        };
        let answer = tokio::time::timeout(
            Duration::from_secs(2),
            self.client.register_capability(vec![registration]),
        );
        match answer.await {
            Ok(Ok(())) => {}
            Ok(Err(error)) => {
                self.log(lsp::MessageType::LOG, format!("file watching: {error}"))
                    .await;
            }
            Err(_) => {
                self.log(
                    lsp::MessageType::LOG,
                    "file watching: no answer to client/registerCapability within 2 s",
                )
                .await;
            }
        }
    }

    async fn log(&self, typ: lsp::MessageType, message: impl std::fmt::Display) {
        self.client.log_message(typ, message).await;
    }

    /// Rebuilds the library roots from the settings, the workspace folders
    /// and `MODELICAPATH`. Reads directory listings only.
    fn apply_settings(&self, settings: Settings) -> Vec<String> {
        let mut state = lock(&self.state);
        let (roots, problems) = config::library_roots(
            state.host.loader(),
            &settings,
            &state.workspace_dirs,
            std::env::var_os("MODELICAPATH"),
        );
        state.host.set_roots(roots);
        state.settings = settings;
        problems
    }

    async fn pull_configuration(&self) {
        let items = vec![lsp::ConfigurationItem {
            scope_uri: None,
            section: Some("causa".to_owned()),
        }];
        // A client that never answers must not keep a handler (and so the
        // server's shutdown) waiting.
        let answer = tokio::time::timeout(Duration::from_secs(2), self.client.configuration(items));
        match answer.await {
            Err(_) => {
                self.log(
                    lsp::MessageType::LOG,
                    "workspace/configuration: no answer within 2 s",
                )
                .await;
            }
            Ok(Ok(values)) => {
                if let Some(value) = values.first().filter(|v| !v.is_null()) {
                    self.settings_changed(value).await;
                }
            }
            Ok(Err(error)) => {
                self.log(
                    lsp::MessageType::LOG,
                    format!("workspace/configuration: {error}"),
                )
                .await;
            }
        }
    }

    async fn settings_changed(&self, value: &serde_json::Value) {
        match Settings::from_json(value) {
            Ok(settings) => {
                let unchanged = lock(&self.state).settings == settings;
                if !unchanged {
                    for problem in self.apply_settings(settings) {
                        self.log(lsp::MessageType::WARNING, problem).await;
                    }
                    self.schedule_diagnostics();
                }
            }
            Err(message) => self.log(lsp::MessageType::WARNING, message).await,
        }
    }

    /// Starts a debounced diagnostics run (syntax, then semantic) for
    /// every open document; see [`crate::diagnostics`].
    fn schedule_diagnostics(&self) {
        let delay = lock(&self.state)
            .settings
            .diagnostics_delay_ms
            .unwrap_or(DEFAULT_DIAGNOSTICS_DELAY_MS);
        self.diagnostics.schedule(Duration::from_millis(delay));
    }

    /// Runs a feature on the blocking pool, on a snapshot of the state (a
    /// fork of the session and copies of the documents), so no lock is
    /// held while it computes: edits and other requests go on meanwhile.
    /// Library files the feature loaded are adopted by the session after.
    async fn with_state<T: Send + 'static>(
        &self,
        what: &'static str,
        f: impl FnOnce(&mut State) -> T + Send + 'static,
    ) -> Result<T> {
        self.with_state_of(what, None, f).await
    }

    /// [`with_state`](Self::with_state) for a request about the document
    /// `uri` only: other documents are not reparsed for it.
    async fn with_doc<T: Send + 'static>(
        &self,
        what: &'static str,
        uri: lsp::Uri,
        f: impl FnOnce(&mut State) -> T + Send + 'static,
    ) -> Result<T> {
        self.with_state_of(what, Some(uri), f).await
    }

    async fn with_state_of<T: Send + 'static>(
        &self,
        what: &'static str,
        doc: Option<lsp::Uri>,
        f: impl FnOnce(&mut State) -> T + Send + 'static,
    ) -> Result<T> {
        let state = Arc::clone(&self.state);
        let _answering = Answering::new(&self.diagnostics.requests);
        let result = dispatch::blocking(what, move || {
            let which = doc.as_ref().map_or(Sync::All, Sync::Only);
            sync_documents(&state, which);
            let (mut snapshot, base_len) = {
                let state = lock(&state);
                (state.snapshot(which), state.host.db().len())
            };
            // An edit that arrived after the sync: parsed in the copy.
            snapshot.sync(which);
            let result = f(&mut snapshot);
            if snapshot.host.db().len() > base_len {
                lock(&state).host.adopt_files(&snapshot.host, base_len);
            }
            result
        })
        .await;
        if let Err(error) = &result {
            self.log(lsp::MessageType::ERROR, &error.message).await;
        }
        result
    }
}

/// Counts a request as being answered while it lives.
struct Answering<'a>(&'a AtomicUsize);

impl<'a> Answering<'a> {
    fn new(count: &'a AtomicUsize) -> Answering<'a> {
        count.fetch_add(1, Ordering::SeqCst);
        Answering(count)
    }
}

impl Drop for Answering<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

fn workspace_dirs(params: &lsp::InitializeParams) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = params
        .workspace_folders
        .iter()
        .flatten()
        .filter_map(|folder| folder.uri.to_file_path().map(|p| p.into_owned()))
        .collect();
    #[allow(
        deprecated,
        reason = "clients that predate workspace folders send root_uri"
    )]
    if dirs.is_empty()
        && let Some(root) = params.root_uri.as_ref().and_then(|uri| uri.to_file_path())
    {
        dirs.push(root.into_owned());
    }
    dirs
}

pub(crate) fn server_capabilities() -> lsp::ServerCapabilities {
    lsp::ServerCapabilities {
        position_encoding: Some(lsp::PositionEncodingKind::UTF16),
        text_document_sync: Some(lsp::TextDocumentSyncCapability::Options(
            lsp::TextDocumentSyncOptions {
                open_close: Some(true),
                change: Some(lsp::TextDocumentSyncKind::INCREMENTAL),
                save: Some(lsp::TextDocumentSyncSaveOptions::Supported(false)),
                ..lsp::TextDocumentSyncOptions::default()
            },
        )),
        document_symbol_provider: Some(lsp::OneOf::Left(true)),
        workspace_symbol_provider: Some(lsp::OneOf::Left(true)),
        document_formatting_provider: Some(lsp::OneOf::Left(true)),
        document_range_formatting_provider: Some(lsp::OneOf::Left(true)),
        hover_provider: Some(lsp::HoverProviderCapability::Simple(true)),
        definition_provider: Some(lsp::OneOf::Left(true)),
        completion_provider: Some(lsp::CompletionOptions {
            trigger_characters: Some(vec![".".to_owned()]),
            ..lsp::CompletionOptions::default()
        }),
        signature_help_provider: Some(lsp::SignatureHelpOptions {
            trigger_characters: Some(vec!["(".to_owned(), ",".to_owned()]),
            retrigger_characters: None,
            work_done_progress_options: lsp::WorkDoneProgressOptions::default(),
        }),
        document_link_provider: Some(lsp::DocumentLinkOptions {
            resolve_provider: Some(false),
            work_done_progress_options: lsp::WorkDoneProgressOptions::default(),
        }),
        folding_range_provider: Some(lsp::FoldingRangeProviderCapability::Simple(true)),
        references_provider: Some(lsp::OneOf::Left(true)),
        document_highlight_provider: Some(lsp::OneOf::Left(true)),
        rename_provider: Some(lsp::OneOf::Right(lsp::RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: lsp::WorkDoneProgressOptions::default(),
        })),
        code_action_provider: Some(lsp::CodeActionProviderCapability::Options(
            lsp::CodeActionOptions {
                code_action_kinds: Some(vec![lsp::CodeActionKind::QUICKFIX]),
                ..lsp::CodeActionOptions::default()
            },
        )),
        inlay_hint_provider: Some(lsp::OneOf::Left(true)),
        code_lens_provider: Some(lsp::CodeLensOptions {
            resolve_provider: Some(false),
        }),
        semantic_tokens_provider: Some(
            lsp::SemanticTokensServerCapabilities::SemanticTokensOptions(
                lsp::SemanticTokensOptions {
                    legend: features::semantic_tokens_legend(),
                    range: Some(true),
                    full: Some(lsp::SemanticTokensFullOptions::Bool(true)),
                    ..lsp::SemanticTokensOptions::default()
                },
            ),
        ),
        ..lsp::ServerCapabilities::default()
    }
}

impl LanguageServer for Backend {
    async fn initialize(&self, params: lsp::InitializeParams) -> Result<lsp::InitializeResult> {
        let started = std::time::Instant::now();
        {
            let mut state = lock(&self.state);
            state.workspace_dirs = workspace_dirs(&params);
            state.trusted = params
                .initialization_options
                .as_ref()
                .and_then(|o| o.get("trusted"))
                .and_then(serde_json::Value::as_bool)
                != Some(false);
            state.watch_files = params
                .capabilities
                .workspace
                .as_ref()
                .and_then(|w| w.did_change_watched_files.as_ref())
                .and_then(|c| c.dynamic_registration)
                .unwrap_or(false);
        }
        let settings = match params
            .initialization_options
            .as_ref()
            .map(Settings::from_json)
        {
            Some(Ok(settings)) => settings,
            Some(Err(message)) => {
                self.log(lsp::MessageType::WARNING, message).await;
                Settings::default()
            }
            None => Settings::default(),
        };
        let problems = dispatch::catch("initialize", || self.apply_settings(settings))
            .unwrap_or_else(|error| vec![error.message.into_owned()]);
        for problem in problems {
            self.log(lsp::MessageType::WARNING, problem).await;
        }
        eprintln!(
            "causa lsp: initialized in {:.1} ms",
            started.elapsed().as_secs_f64() * 1e3
        );
        Ok(lsp::InitializeResult {
            capabilities: server_capabilities(),
            server_info: Some(lsp::ServerInfo {
                name: "causa".to_owned(),
                version: Some(env!("CARGO_PKG_VERSION").to_owned()),
            }),
            offset_encoding: None,
        })
    }

    async fn initialized(&self, _: lsp::InitializedParams) {
        self.pull_configuration().await;
        if lock(&self.state).watch_files {
            self.watch_files().await;
        }
    }

    async fn did_change_watched_files(&self, params: lsp::DidChangeWatchedFilesParams) {
        let result = dispatch::catch("didChangeWatchedFiles", || {
            let mut state = lock(&self.state);
            let mut changed = 0;
            for event in &params.changes {
                let Some(path) = event.uri.to_file_path() else {
                    continue;
                };
                if state.host.refresh_from_disk(&path) {
                    changed += 1;
                }
            }
            changed
        });
        match result {
            // A created file may hold a class others failed to find, so
            // every event reruns the diagnostics of the open documents.
            Ok(_) => self.schedule_diagnostics(),
            Err(error) => self.log(lsp::MessageType::ERROR, error.message).await,
        }
    }

    async fn shutdown(&self) -> Result<()> {
        Ok(())
    }

    async fn did_change_configuration(&self, params: lsp::DidChangeConfigurationParams) {
        if params.settings.is_null() || params.settings.as_object().is_some_and(|o| o.is_empty()) {
            self.pull_configuration().await;
        } else {
            self.settings_changed(&params.settings).await;
        }
    }

    async fn did_open(&self, params: lsp::DidOpenTextDocumentParams) {
        let doc = params.text_document;
        let result = dispatch::catch("didOpen", || {
            let mut state = lock(&self.state);
            let path = path_of(&doc.uri);
            // Register the path first: the parse needs the file's id.
            let mut change = Change::new();
            change.set_file_text(path.clone(), doc.text.as_str());
            state.host.apply_change(change);
            let Some(file) = state.host.db().try_file_id(&path) else {
                return;
            };
            let document = Document::new(path.clone(), file, doc.version, &doc.text);
            let mut change = Change::new();
            change.set_file_text_parsed(path, Arc::clone(&document.text), document.parse.clone());
            state.host.apply_change(change);
            state.docs.insert(doc.uri.clone(), document);
        });
        if let Err(error) = result {
            self.log(lsp::MessageType::ERROR, error.message).await;
        }
        self.schedule_diagnostics();
    }

    async fn did_change(&self, params: lsp::DidChangeTextDocumentParams) {
        let uri = params.text_document.uri;
        let version = params.text_document.version;
        // Applied before any `.await`, so edits keep their order.
        let result = dispatch::catch("didChange", || {
            let mut state = lock(&self.state);
            let Some(doc) = state.docs.get_mut(&uri) else {
                return false;
            };
            // The rope only: the reparse waits for the next reader.
            doc.apply_changes(version, params.content_changes);
            true
        });
        match result {
            Ok(true) => {}
            Ok(false) => {
                self.log(
                    lsp::MessageType::WARNING,
                    format!(
                        "didChange for a document that is not open: {}",
                        uri.as_str()
                    ),
                )
                .await;
            }
            Err(error) => self.log(lsp::MessageType::ERROR, error.message).await,
        }
        self.schedule_diagnostics();
    }

    async fn document_symbol(
        &self,
        params: lsp::DocumentSymbolParams,
    ) -> Result<Option<lsp::DocumentSymbolResponse>> {
        let uri = params.text_document.uri;
        self.with_doc("documentSymbol", uri.clone(), move |state| {
            features::document_symbols(state, &uri).map(lsp::DocumentSymbolResponse::Nested)
        })
        .await
    }

    async fn symbol(
        &self,
        params: lsp::WorkspaceSymbolParams,
    ) -> Result<Option<lsp::WorkspaceSymbolResponse>> {
        let query = params.query;
        self.with_state("workspace/symbol", move |state| {
            Some(lsp::WorkspaceSymbolResponse::Nested(
                features::workspace_symbols(state, &query),
            ))
        })
        .await
    }

    async fn formatting(
        &self,
        params: lsp::DocumentFormattingParams,
    ) -> Result<Option<Vec<lsp::TextEdit>>> {
        let uri = params.text_document.uri;
        self.with_doc("formatting", uri.clone(), move |state| {
            features::format(state, &uri, None)
        })
        .await?
    }

    async fn range_formatting(
        &self,
        params: lsp::DocumentRangeFormattingParams,
    ) -> Result<Option<Vec<lsp::TextEdit>>> {
        let uri = params.text_document.uri;
        let range = params.range;
        self.with_doc("rangeFormatting", uri.clone(), move |state| {
            features::format(state, &uri, Some(range))
        })
        .await?
    }

    async fn hover(&self, params: lsp::HoverParams) -> Result<Option<lsp::Hover>> {
        let at = params.text_document_position_params;
        self.with_doc("hover", at.text_document.uri.clone(), move |state| {
            features::hover(state, &at)
        })
        .await
    }

    async fn goto_definition(
        &self,
        params: lsp::GotoDefinitionParams,
    ) -> Result<Option<lsp::GotoDefinitionResponse>> {
        let at = params.text_document_position_params;
        self.with_doc("definition", at.text_document.uri.clone(), move |state| {
            features::definition(state, &at)
        })
        .await
    }

    async fn completion(
        &self,
        params: lsp::CompletionParams,
    ) -> Result<Option<lsp::CompletionResponse>> {
        let at = params.text_document_position;
        self.with_doc("completion", at.text_document.uri.clone(), move |state| {
            features::completion(state, &at)
        })
        .await
    }

    async fn signature_help(
        &self,
        params: lsp::SignatureHelpParams,
    ) -> Result<Option<lsp::SignatureHelp>> {
        let at = params.text_document_position_params;
        self.with_doc(
            "signatureHelp",
            at.text_document.uri.clone(),
            move |state| features::signature_help(state, &at),
        )
        .await
    }

    async fn document_link(
        &self,
        params: lsp::DocumentLinkParams,
    ) -> Result<Option<Vec<lsp::DocumentLink>>> {
        let uri = params.text_document.uri;
        self.with_doc("documentLink", uri.clone(), move |state| {
            features::document_links(state, &uri)
        })
        .await
    }

    async fn folding_range(
        &self,
        params: lsp::FoldingRangeParams,
    ) -> Result<Option<Vec<lsp::FoldingRange>>> {
        let uri = params.text_document.uri;
        self.with_doc("foldingRange", uri.clone(), move |state| {
            features::folding_ranges(state, &uri)
        })
        .await
    }

    async fn semantic_tokens_full(
        &self,
        params: lsp::SemanticTokensParams,
    ) -> Result<Option<lsp::SemanticTokensResult>> {
        let uri = params.text_document.uri;
        self.with_doc("semanticTokens/full", uri.clone(), move |state| {
            features::semantic_tokens(state, &uri, None).map(lsp::SemanticTokensResult::Tokens)
        })
        .await
    }

    async fn semantic_tokens_range(
        &self,
        params: lsp::SemanticTokensRangeParams,
    ) -> Result<Option<lsp::SemanticTokensRangeResult>> {
        let uri = params.text_document.uri;
        let range = params.range;
        self.with_doc("semanticTokens/range", uri.clone(), move |state| {
            features::semantic_tokens(state, &uri, Some(range))
                .map(lsp::SemanticTokensRangeResult::Tokens)
        })
        .await
    }

    async fn references(&self, params: lsp::ReferenceParams) -> Result<Option<Vec<lsp::Location>>> {
        self.with_state("references", move |state| {
            navigation::references(state, &params)
        })
        .await
    }

    async fn document_highlight(
        &self,
        params: lsp::DocumentHighlightParams,
    ) -> Result<Option<Vec<lsp::DocumentHighlight>>> {
        let at = params.text_document_position_params;
        self.with_doc(
            "documentHighlight",
            at.text_document.uri.clone(),
            move |state| navigation::document_highlight(state, &at),
        )
        .await
    }

    async fn prepare_rename(
        &self,
        params: lsp::TextDocumentPositionParams,
    ) -> Result<Option<lsp::PrepareRenameResponse>> {
        self.with_state("prepareRename", move |state| {
            navigation::prepare_rename(state, &params)
        })
        .await?
    }

    async fn rename(&self, params: lsp::RenameParams) -> Result<Option<lsp::WorkspaceEdit>> {
        self.with_state("rename", move |state| navigation::rename(state, &params))
            .await?
    }

    async fn code_action(
        &self,
        params: lsp::CodeActionParams,
    ) -> Result<Option<lsp::CodeActionResponse>> {
        self.with_doc(
            "codeAction",
            params.text_document.uri.clone(),
            move |state| navigation::code_actions(state, &params),
        )
        .await
    }

    async fn inlay_hint(
        &self,
        params: lsp::InlayHintParams,
    ) -> Result<Option<Vec<lsp::InlayHint>>> {
        self.with_doc(
            "inlayHint",
            params.text_document.uri.clone(),
            move |state| navigation::inlay_hints(state, &params),
        )
        .await
    }

    async fn code_lens(&self, params: lsp::CodeLensParams) -> Result<Option<Vec<lsp::CodeLens>>> {
        let uri = params.text_document.uri;
        self.with_doc("codeLens", uri.clone(), move |state| {
            navigation::code_lenses(state, &uri)
        })
        .await
    }

    async fn did_close(&self, params: lsp::DidCloseTextDocumentParams) {
        let uri = params.text_document.uri;
        let closed = {
            let mut state = lock(&self.state);
            let closed = state.docs.remove(&uri);
            if let Some(doc) = &closed {
                let mut change = Change::new();
                change.close_file(doc.path.clone());
                state.host.apply_change(change);
            }
            state.published.remove(&uri);
            state.semantic.remove(&uri);
            closed.is_some()
        };
        if closed {
            self.client.publish_diagnostics(uri, Vec::new(), None).await;
        }
    }
}
