//! `ergc lsp`: a language server for mission files (Language Server Protocol 3.17, JSON-RPC).
//!
//! The server keeps each open document's text and re-runs the front end and the compiler's checks ([`ergc::pipeline::front_end_and_compile`], as `ergc check` does)
//! on every change, publishing the same diagnostics, codes and spans as `ergc check`, with
//! positions converted to UTF-16 ([`position`]). A syntax error costs its item only: the
//! requests below are answered from the items that parse. On request it answers:
//!
//! | request | answer |
//! |---|---|
//! | `textDocument/hover` | a name's declaration (a region's shape and dimensions, a param's value), a formula's kind (state / task / monitor-only) and, for a task, its compiled barrier: γ, t*, window ([`hover`]) |
//! | `textDocument/definition` | the declaration of the region, obstacle, let, param or signal under the cursor (`x`, `y`, `z`: the plant) |
//! | `textDocument/references` | every use of it ([`analysis`]) |
//! | `textDocument/documentSymbol` | the file's items, with block entries as children |
//! | `textDocument/formatting` | one edit replacing the text by [`ergc::fmt::format`]'s (none if the file does not parse) |
//! | `textDocument/codeAction` | "did you mean" quick fixes: the replacements the checker suggests for an unknown name, key or word |
//!
//! The transport is the caller's ([`run`] takes a [`Connection`]): `ergc lsp` passes stdio
//! through [`transport`]'s bounded framing, the tests an in-memory pair. A request that panics
//! gets an error reply; the server goes on.
//!
//! Analyses run off the request loop: a changed document is stored at once and analysed (front
//! end and compiler) on a separate thread, which publishes its diagnostics when done. A request
//! about a document waits at most 2 s for that document's analysis and is otherwise answered
//! with `ContentModified`, so no analysis, however long, holds up the loop.

pub mod analysis;
pub mod hover;
pub mod position;
pub mod transport;

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};

use lsp_server::{Connection, ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types::notification::{DidChangeTextDocument, DidCloseTextDocument, DidOpenTextDocument, Notification as _, PublishDiagnostics};
use lsp_types::request::{CodeActionRequest, DocumentSymbolRequest, Formatting, GotoDefinition, HoverRequest, References, Request as _};
use lsp_types::{
    CodeAction, CodeActionKind, CodeActionOrCommand, CodeActionParams, CodeActionProviderCapability, DiagnosticRelatedInformation,
    DiagnosticSeverity, DidChangeTextDocumentParams, DidCloseTextDocumentParams, DidOpenTextDocumentParams, DocumentFormattingParams,
    DocumentSymbol, DocumentSymbolParams, DocumentSymbolResponse, GotoDefinitionParams, GotoDefinitionResponse, Hover, HoverContents,
    HoverParams, HoverProviderCapability, InitializeResult, Location, MarkupContent, MarkupKind, NumberOrString, OneOf,
    PositionEncodingKind, PublishDiagnosticsParams, Range, ReferenceParams, ServerCapabilities, ServerInfo, SymbolKind,
    TextDocumentSyncCapability, TextDocumentSyncKind, TextEdit, Uri, WorkspaceEdit,
};

use analysis::{Analysis, DeclKind};
use ergc::check::{self, CheckError, CheckOptions, Checked};
use ergc::compile::{self, Program};
use ergc::diagnostics::{Diagnostic, Severity};
use ergc::pipeline::front_end_and_compile;
use ergc::span::{FileId, Span};
use ergc::syntax::ast::*;
use position::LineIndex;

/// The file id of every document (each is analysed on its own).
const FILE: FileId = 0;

/// One open document and what the front end made of it.
struct Document {
    text: String,
    version: i32,
    index: LineIndex,
    /// The AST of the items that parse ([`ergc::pipeline::front_end`] recovers item by item).
    ast: Option<SourceFile>,
    /// The checker's result on those items.
    checked: Option<Checked>,
    /// Every diagnostic of the front end and the compiler's checks (as `ergc check` prints them).
    diagnostics: Vec<Diagnostic>,
    /// The compiled program, computed on the first hover that needs it.
    program: Option<Option<Program>>,
    /// Whether the fields above are the analysis of `text` (`false` while the analysis thread
    /// works on it).
    current: bool,
}

impl Document {
    /// The front end's view of `text`; a text over the 64 MiB input limit of `ergc check`
    /// is not analysed and gets one E0105 instead.
    fn new(uri: &Uri, text: String, version: i32) -> Self {
        let limit = crate::cli::MAX_INPUT_BYTES;
        if text.len() as u64 > limit {
            let d = ergc::diagnostics::Diagnostic::error(
                ergc::diagnostics::Code::E0105,
                format!("the document is {} bytes, over the {} MiB input limit; it is not analysed", text.len(), limit >> 20),
            );
            let index = LineIndex::new(&text);
            return Document { text, version, index, ast: None, checked: None, diagnostics: vec![d], program: Some(None), current: true };
        }
        let index = LineIndex::new(&text);
        // The same front door as `ergc check`: the front end, then the compiler's checks for a
        // mission with a plant and no error (the program is kept for hovers).
        let compiled = front_end_and_compile(FILE, text.as_bytes(), &CheckOptions { name: mission_name(uri), overrides: vec![] });
        let fe = compiled.front_end;
        let mut diagnostics = fe.diagnostics;
        let compiles = !diagnostics.iter().any(|d| d.severity == Severity::Error) && fe.mission.as_ref().is_some_and(|m| m.plant.is_some());
        if compiles {
            diagnostics.extend(compiled.compile_diagnostics);
        }
        let program = compiles.then_some(compiled.program);
        let checked = fe.ast.is_some().then_some(Checked { mission: fe.mission, problems: fe.problems });
        Document { text, version, index, ast: fe.ast, checked, diagnostics, program, current: true }
    }

    /// `text`, its analysis not done yet.
    fn pending(text: String, version: i32) -> Self {
        let index = LineIndex::new(&text);
        Document { text, version, index, ast: None, checked: None, diagnostics: vec![], program: None, current: false }
    }

    /// The full analysis, program included (what the analysis thread computes).
    fn analysed(uri: &Uri, text: String, version: i32) -> Self {
        let mut doc = Document::new(uri, text, version);
        doc.program();
        doc
    }

    fn mission(&self) -> Option<&check::Mission> {
        self.checked.as_ref()?.mission.as_ref()
    }

    fn program(&mut self) -> Option<&Program> {
        if self.program.is_none() {
            let program = self.mission().filter(|m| m.plant.is_some()).and_then(|m| compile::compile(m).ok()).map(|(p, _)| p);
            self.program = Some(program);
        }
        self.program.as_ref().and_then(Option::as_ref)
    }

    fn range(&self, span: Span) -> Range {
        self.index.range(&self.text, span)
    }

    fn offset(&self, position: lsp_types::Position) -> u32 {
        self.index.offset(&self.text, position) as u32
    }
}

/// The mission name `ergc check` would use: the file stem of the document's path.
fn mission_name(uri: &Uri) -> String {
    let path = uri.path().as_str();
    let last = path.rsplit('/').next().unwrap_or(path);
    let stem = last.strip_suffix(".stl").unwrap_or(last);
    if stem.is_empty() {
        "mission".into()
    } else {
        stem.to_string()
    }
}

/// The capabilities `ergc lsp` announces.
pub fn capabilities() -> ServerCapabilities {
    ServerCapabilities {
        position_encoding: Some(PositionEncodingKind::UTF16),
        text_document_sync: Some(TextDocumentSyncCapability::Kind(TextDocumentSyncKind::INCREMENTAL)),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        references_provider: Some(OneOf::Left(true)),
        document_symbol_provider: Some(OneOf::Left(true)),
        document_formatting_provider: Some(OneOf::Left(true)),
        code_action_provider: Some(CodeActionProviderCapability::Simple(true)),
        ..ServerCapabilities::default()
    }
}

/// Runs the server on `connection` until the client sends `exit` (or hangs up). After
/// `shutdown`, requests get an error reply (`InvalidRequest`) and notifications are ignored
/// until `exit`. Errs (with a message) only when the protocol breaks: no `initialize` first, or
/// the client gone while a reply is pending. Framing errors never reach here
/// ([`transport`] answers them).
pub fn run(connection: &Connection) -> Result<(), String> {
    serve(connection).map_err(|e| e.to_string())
}

fn serve(connection: &Connection) -> Result<(), Box<dyn std::error::Error>> {
    let (id, _params) = connection.initialize_start()?;
    let result = InitializeResult {
        capabilities: capabilities(),
        server_info: Some(ServerInfo { name: "ergc".into(), version: Some(env!("CARGO_PKG_VERSION").into()) }),
    };
    connection.initialize_finish(id, serde_json::to_value(result).unwrap_or_default())?;
    let (jobs, job_queue) = std::sync::mpsc::channel::<Job>();
    let (done, results) = std::sync::mpsc::channel::<(Uri, Document)>();
    std::thread::Builder::new().name("lsp-analysis".into()).spawn(move || analysis_thread(job_queue, done))?;
    let mut server = Server { documents: HashMap::new(), outbox: Vec::new(), jobs, results };
    let mut shutting_down = false;
    loop {
        let message = match connection.receiver.recv_timeout(POLL) {
            Ok(m) => m,
            Err(e) if e.is_timeout() => {
                server.apply_results();
                for message in server.outbox.drain(..) {
                    send(connection, message)?;
                }
                continue;
            }
            Err(_) => break,
        };
        server.apply_results();
        match message {
            Message::Request(request) if request.method == "shutdown" => {
                shutting_down = true;
                send(connection, Message::Response(Response::new_ok(request.id, serde_json::Value::Null)))?;
            }
            // After `shutdown` every request is answered with an error (LSP 3.17), not by exiting.
            Message::Request(request) if shutting_down => {
                let reply = Response::new_err(request.id, ErrorCode::InvalidRequest as i32, "ergc lsp: the server is shutting down".into());
                send(connection, Message::Response(reply))?;
            }
            Message::Notification(n) if n.method == "exit" => return Ok(()),
            Message::Request(request) => {
                let id = request.id.clone();
                let response = catch_unwind(AssertUnwindSafe(|| server.request(request)))
                    .unwrap_or_else(|_| Response::new_err(id, ErrorCode::InternalError as i32, "ergc lsp: internal error".into()));
                // Diagnostics of an analysis the request waited for go first, as they were
                // computed first.
                for message in server.outbox.drain(..) {
                    send(connection, message)?;
                }
                send(connection, Message::Response(response))?;
            }
            Message::Notification(notification) => {
                // A panic while analysing a document is not fatal: its diagnostics are skipped.
                let _ = catch_unwind(AssertUnwindSafe(|| server.notification(notification)));
            }
            Message::Response(_) => {}
        }
        for message in server.outbox.drain(..) {
            send(connection, message)?;
        }
    }
    Ok(())
}

/// How often the request loop looks for finished analyses while no message arrives.
const POLL: std::time::Duration = std::time::Duration::from_millis(20);

/// How long a request about a document waits for the document's analysis before it is
/// answered with `ContentModified` (the client asks again): the request loop never waits on a
/// long analysis for more than this.
const ANALYSIS_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// A document to analyse.
struct Job {
    uri: Uri,
    text: String,
    version: i32,
}

/// The analysis thread: front end and compiler for each job, off the request loop. Jobs that
/// queued up while it worked are coalesced (only the newest text of each document is
/// analysed). A panic in an analysis yields a document without analysis, not a dead thread.
fn analysis_thread(jobs: std::sync::mpsc::Receiver<Job>, done: std::sync::mpsc::Sender<(Uri, Document)>) {
    while let Ok(first) = jobs.recv() {
        let mut latest: Vec<Job> = vec![first];
        while let Ok(job) = jobs.try_recv() {
            latest.retain(|j| j.uri != job.uri);
            latest.push(job);
        }
        for Job { uri, text, version } in latest {
            let doc = catch_unwind(AssertUnwindSafe(|| Document::analysed(&uri, text.clone(), version))).unwrap_or_else(|_| {
                let mut d = Document::pending(text, version);
                d.current = true;
                d.program = Some(None);
                d
            });
            if done.send((uri, doc)).is_err() {
                return;
            }
        }
    }
}

/// The `textDocument.uri` of a request's parameters, if it has one.
fn request_uri(r: &Request) -> Option<Uri> {
    r.params.get("textDocument")?.get("uri")?.as_str()?.parse().ok()
}

fn send(connection: &Connection, message: Message) -> Result<(), Box<dyn std::error::Error>> {
    connection.sender.send(message).map_err(|_| "the client hung up".into())
}

struct Server {
    documents: HashMap<Uri, Document>,
    outbox: Vec<Message>,
    /// To the analysis thread.
    jobs: std::sync::mpsc::Sender<Job>,
    /// From it.
    results: std::sync::mpsc::Receiver<(Uri, Document)>,
}

/// Decodes a request's parameters, or answers `InvalidParams`.
fn params<P: serde::de::DeserializeOwned>(request: &Request) -> Result<P, Response> {
    serde_json::from_value(request.params.clone())
        .map_err(|e| Response::new_err(request.id.clone(), ErrorCode::InvalidParams as i32, format!("invalid parameters: {e}")))
}

fn ok<R: serde::Serialize>(id: RequestId, result: R) -> Response {
    Response::new_ok(id, result)
}

impl Server {
    fn notification(&mut self, n: Notification) {
        match n.method.as_str() {
            DidOpenTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<DidOpenTextDocumentParams>(n.params) {
                    self.submit(p.text_document.uri, p.text_document.text, p.text_document.version);
                }
            }
            DidChangeTextDocument::METHOD => {
                let Ok(p) = serde_json::from_value::<DidChangeTextDocumentParams>(n.params) else { return };
                let uri = p.text_document.uri;
                let Some(old) = self.documents.remove(&uri) else { return };
                let mut text = old.text;
                for change in p.content_changes {
                    match change.range {
                        Some(range) => {
                            let index = LineIndex::new(&text);
                            let start = index.offset(&text, range.start);
                            let end = index.offset(&text, range.end).max(start);
                            text.replace_range(start..end, &change.text);
                        }
                        None => text = change.text,
                    }
                }
                self.submit(uri, text, p.text_document.version);
            }
            DidCloseTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<DidCloseTextDocumentParams>(n.params) {
                    self.documents.remove(&p.text_document.uri);
                    let clear = PublishDiagnosticsParams { uri: p.text_document.uri, diagnostics: vec![], version: None };
                    self.outbox.push(Message::Notification(Notification::new(PublishDiagnostics::METHOD.into(), clear)));
                }
            }
            _ => {}
        }
    }

    /// Stores `text` at once and hands its analysis to the analysis thread; the diagnostics
    /// are published when it is done ([`Server::apply_results`]).
    fn submit(&mut self, uri: Uri, text: String, version: i32) {
        let job = Job { uri: uri.clone(), text: text.clone(), version };
        self.documents.insert(uri, Document::pending(text, version));
        let _ = self.jobs.send(job);
    }

    /// Takes every finished analysis that is still of the document's current version, and
    /// publishes its diagnostics.
    fn apply_results(&mut self) {
        while let Ok((uri, doc)) = self.results.try_recv() {
            self.apply(uri, doc);
        }
    }

    fn apply(&mut self, uri: Uri, doc: Document) {
        let current = self.documents.get(&uri).is_some_and(|d| !d.current && d.version == doc.version && d.text == doc.text);
        if current {
            self.publish(&uri, &doc);
            self.documents.insert(uri, doc);
        }
    }

    /// Waits up to [`ANALYSIS_WAIT`] for `uri`'s analysis; whether it is current.
    fn wait_for(&mut self, uri: &Uri) -> bool {
        let deadline = std::time::Instant::now() + ANALYSIS_WAIT;
        loop {
            match self.documents.get(uri) {
                None => return true,
                Some(d) if d.current => return true,
                Some(_) => {}
            }
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.results.recv_timeout(left) {
                Ok((u, doc)) => self.apply(u, doc),
                Err(_) => return false,
            }
        }
    }

    fn publish(&mut self, uri: &Uri, doc: &Document) {
        let diagnostics = doc.diagnostics.iter().map(|d| to_lsp(uri, doc, d)).collect();
        let params = PublishDiagnosticsParams { uri: uri.clone(), diagnostics, version: Some(doc.version) };
        self.outbox.push(Message::Notification(Notification::new(PublishDiagnostics::METHOD.into(), params)));
    }

    fn request(&mut self, r: Request) -> Response {
        let id = r.id.clone();
        if let Some(uri) = request_uri(&r) {
            if !self.wait_for(&uri) {
                let message = "ergc lsp: the document is still being analysed; ask again".to_string();
                return Response::new_err(id, ErrorCode::ContentModified as i32, message);
            }
        }
        let result = match r.method.as_str() {
            HoverRequest::METHOD => params::<HoverParams>(&r).map(|p| {
                let at = p.text_document_position_params;
                ok(id.clone(), self.documents.get_mut(&at.text_document.uri).and_then(|doc| hover_reply(doc, at.position)))
            }),
            GotoDefinition::METHOD => params::<GotoDefinitionParams>(&r).map(|p| {
                let at = p.text_document_position_params;
                let reply = self.documents.get(&at.text_document.uri).and_then(|doc| {
                    let ast = doc.ast.as_ref()?;
                    let a = Analysis::new(ast);
                    let d = a.decl_at(doc.offset(at.position))?;
                    let location = Location { uri: at.text_document.uri.clone(), range: doc.range(a.decls[d].name_span) };
                    Some(GotoDefinitionResponse::Scalar(location))
                });
                ok(id.clone(), reply)
            }),
            References::METHOD => params::<ReferenceParams>(&r).map(|p| {
                let at = p.text_document_position;
                let reply = self.documents.get(&at.text_document.uri).and_then(|doc| {
                    let ast = doc.ast.as_ref()?;
                    let a = Analysis::new(ast);
                    let d = a.decl_at(doc.offset(at.position))?;
                    let mut spans = a.references(d);
                    if p.context.include_declaration && a.decls[d].kind != DeclKind::PlantOutput {
                        spans.insert(0, a.decls[d].name_span);
                    }
                    let uri = &at.text_document.uri;
                    Some(spans.into_iter().map(|s| Location { uri: uri.clone(), range: doc.range(s) }).collect::<Vec<_>>())
                });
                ok(id.clone(), reply)
            }),
            DocumentSymbolRequest::METHOD => params::<DocumentSymbolParams>(&r).map(|p| {
                let reply = self
                    .documents
                    .get(&p.text_document.uri)
                    .and_then(|doc| Some(DocumentSymbolResponse::Nested(symbols(doc, doc.ast.as_ref()?))));
                ok(id.clone(), reply)
            }),
            Formatting::METHOD => params::<DocumentFormattingParams>(&r).map(|p| {
                let reply = self.documents.get(&p.text_document.uri).and_then(|doc| {
                    let formatted = ergc::fmt::format(FILE, &doc.text).ok()?;
                    Some(if formatted == doc.text {
                        vec![]
                    } else {
                        vec![TextEdit { range: doc.index.whole(&doc.text), new_text: formatted }]
                    })
                });
                ok(id.clone(), reply)
            }),
            CodeActionRequest::METHOD => params::<CodeActionParams>(&r).map(|p| {
                let reply = self.documents.get(&p.text_document.uri).map(|doc| code_actions(&p.text_document.uri, doc, p.range));
                ok(id.clone(), reply)
            }),
            _ => Ok(Response::new_err(id.clone(), ErrorCode::MethodNotFound as i32, format!("ergc lsp does not handle `{}`", r.method))),
        };
        result.unwrap_or_else(|e| e)
    }
}

fn hover_reply(doc: &mut Document, position: lsp_types::Position) -> Option<Hover> {
    let offset = doc.offset(position);
    doc.program();
    let ast = doc.ast.as_ref()?;
    let program = doc.program.as_ref().and_then(Option::as_ref);
    let (text, span) = hover::hover(ast, offset, doc.checked.as_ref().and_then(|c| c.mission.as_ref()), program)?;
    Some(Hover { contents: HoverContents::Markup(MarkupContent { kind: MarkupKind::Markdown, value: text }), range: Some(doc.range(span)) })
}

/// An ergc diagnostic as an LSP one: the primary label's range, the code, the message with its
/// notes and help (as `ergc check --message-format short` would not show them), and the
/// secondary labels as related information.
fn to_lsp(uri: &Uri, doc: &Document, d: &Diagnostic) -> lsp_types::Diagnostic {
    let range = d.span().map_or_else(Range::default, |s| doc.range(s));
    let mut message = d.message.clone();
    for note in &d.notes {
        message.push_str("\nnote: ");
        message.push_str(note);
    }
    if let Some(help) = &d.help {
        message.push_str("\nhelp: ");
        message.push_str(help);
    }
    let related: Vec<DiagnosticRelatedInformation> = d
        .labels
        .iter()
        .filter(|l| !l.primary)
        .map(|l| DiagnosticRelatedInformation {
            location: Location { uri: uri.clone(), range: doc.range(l.span) },
            message: if l.message.is_empty() { "related".into() } else { l.message.clone() },
        })
        .collect();
    lsp_types::Diagnostic {
        range,
        severity: Some(match d.severity {
            Severity::Error => DiagnosticSeverity::ERROR,
            Severity::Warning => DiagnosticSeverity::WARNING,
        }),
        code: Some(NumberOrString::String(d.code.as_str().into())),
        source: Some("ergc".into()),
        message,
        related_information: if related.is_empty() { None } else { Some(related) },
        ..lsp_types::Diagnostic::default()
    }
}

/// The checker's "did you mean" replacements for the problem `e`: for an unknown name all its
/// candidates, for an unknown key the candidates when there are at most three (as the
/// diagnostic's help says), for an unknown word the three closest.
fn suggestions(e: &CheckError) -> Option<(Span, &[String])> {
    match e {
        CheckError::UnknownName { span, candidates, .. } => Some((*span, candidates)),
        CheckError::UnknownKey { span, candidates, .. } if candidates.len() <= 3 => Some((*span, candidates)),
        CheckError::UnknownWord { span, candidates, .. } => Some((*span, &candidates[..candidates.len().min(3)])),
        _ => None,
    }
}

fn code_actions(uri: &Uri, doc: &Document, range: Range) -> Vec<CodeActionOrCommand> {
    let Some(checked) = &doc.checked else { return vec![] };
    let (from, to) = (doc.offset(range.start), doc.offset(range.end));
    let mut actions = Vec::new();
    for problem in &checked.problems {
        let Some((span, candidates)) = suggestions(problem) else { continue };
        if span.end < from || span.start > to {
            continue;
        }
        let diagnostic = to_lsp(uri, doc, &Diagnostic::from(problem));
        for (i, candidate) in candidates.iter().enumerate() {
            let edit = TextEdit { range: doc.range(span), new_text: candidate.clone() };
            actions.push(CodeActionOrCommand::CodeAction(CodeAction {
                title: format!("Replace `{}` with `{candidate}`", &doc.text[span.range()]),
                kind: Some(CodeActionKind::QUICKFIX),
                diagnostics: Some(vec![diagnostic.clone()]),
                edit: Some(WorkspaceEdit { changes: Some(HashMap::from([(uri.clone(), vec![edit])])), ..WorkspaceEdit::default() }),
                is_preferred: Some(i == 0 && candidates.len() == 1),
                ..CodeAction::default()
            }));
        }
    }
    actions
}

/// The document's outline: one symbol per item (per name for `signal a, b`), block entries as
/// children.
fn symbols(doc: &Document, ast: &SourceFile) -> Vec<DocumentSymbol> {
    #[allow(deprecated)] // `deprecated` is a required field of the struct
    fn symbol(doc: &Document, name: String, detail: Option<String>, kind: SymbolKind, span: Span, name_span: Span) -> DocumentSymbol {
        DocumentSymbol {
            name,
            detail,
            kind,
            tags: None,
            deprecated: None,
            range: doc.range(span),
            selection_range: doc.range(name_span),
            children: None,
        }
    }
    fn entries(doc: &Document, block: &Block) -> Option<Vec<DocumentSymbol>> {
        let children: Vec<DocumentSymbol> = block
            .entries
            .iter()
            .map(|e| {
                let mut s = symbol(doc, e.key.name.clone(), None, SymbolKind::FIELD, e.span, e.key.span);
                if let Value::Block(inner) = &e.value {
                    s.children = entries(doc, inner);
                } else {
                    s.detail = Some(short(ergc::syntax::print::print_value(&e.value)));
                }
                s
            })
            .collect();
        (!children.is_empty()).then_some(children)
    }
    let mut out = Vec::new();
    for item in &ast.items {
        match &item.kind {
            ItemKind::Plant { kind, body } => {
                let mut s = symbol(doc, format!("plant {}", kind.name), None, SymbolKind::CLASS, item.span, kind.span);
                s.children = entries(doc, body);
                out.push(s);
            }
            ItemKind::Setting { keyword, body } => {
                let mut s = symbol(doc, keyword.name.clone(), None, SymbolKind::NAMESPACE, item.span, keyword.span);
                s.children = entries(doc, body);
                out.push(s);
            }
            ItemKind::Region { obstacle, name, shape } => {
                let detail = format!("{} {}", if *obstacle { "obstacle" } else { "region" }, shape.name.name);
                out.push(symbol(doc, name.name.clone(), Some(detail), SymbolKind::OBJECT, item.span, name.span));
            }
            ItemKind::Param { name, value } => {
                let detail = short(ergc::syntax::print::print_expr(value));
                out.push(symbol(doc, name.name.clone(), Some(detail), SymbolKind::CONSTANT, item.span, name.span));
            }
            ItemKind::Signal { names } => {
                for n in names {
                    out.push(symbol(doc, n.name.clone(), Some("signal".into()), SymbolKind::VARIABLE, item.span, n.span));
                }
            }
            ItemKind::Let { name, .. } => {
                out.push(symbol(doc, name.name.clone(), Some("let".into()), SymbolKind::FUNCTION, item.span, name.span))
            }
            ItemKind::Spec { formula } => {
                let keyword = Span { end: item.span.start + 4, ..item.span };
                let detail = short(ergc::syntax::print::print_formula(formula));
                out.push(symbol(doc, "spec".into(), Some(detail), SymbolKind::EVENT, item.span, keyword));
            }
        }
    }
    out
}

/// At most 80 characters of `text` (an outline's detail, not the whole formula).
fn short(text: String) -> String {
    match text.char_indices().nth(80) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text,
    }
}
