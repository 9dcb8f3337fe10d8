//! `ergc lsp`: a language server for mission files (Language Server Protocol 3.17, JSON-RPC).
//!
//! The server keeps each open document's text and re-runs the front end and the compiler's checks ([`ergc::pipeline::front_end_and_compile`], as `ergc check` does)
//! on every change, publishing the same diagnostics, codes and spans as `ergc check`, with
//! positions converted to UTF-16 ([`position`]). On request it answers:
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
//! The transport is the caller's ([`run`] takes a [`Connection`]): `ergc lsp` passes stdio, the
//! tests an in-memory pair. A request that panics gets an error reply; the server goes on.

pub mod analysis;
pub mod hover;
pub mod position;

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
    /// The AST, if the text parses.
    ast: Option<SourceFile>,
    /// The checker's result, if the text parses.
    checked: Option<Checked>,
    /// Every diagnostic of the front end (as `ergc check` prints them).
    diagnostics: Vec<Diagnostic>,
    /// The compiled program, computed on the first hover that needs it.
    program: Option<Option<Program>>,
}

impl Document {
    fn new(uri: &Uri, text: String, version: i32) -> Self {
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
        Document { text, version, index, ast: fe.ast, checked, diagnostics, program }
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

/// Runs the server on `connection` until the client sends `shutdown` and `exit` (or hangs up).
/// Errs (with a message) only when the protocol breaks: no `initialize` first, an unexpected
/// message during shutdown, or the client gone while a reply is pending.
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
    let mut server = Server { documents: HashMap::new(), outbox: Vec::new() };
    for message in &connection.receiver {
        match message {
            Message::Request(request) => {
                if connection.handle_shutdown(&request)? {
                    return Ok(());
                }
                let id = request.id.clone();
                let response = catch_unwind(AssertUnwindSafe(|| server.request(request)))
                    .unwrap_or_else(|_| Response::new_err(id, ErrorCode::InternalError as i32, "ergc lsp: internal error".into()));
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

fn send(connection: &Connection, message: Message) -> Result<(), Box<dyn std::error::Error>> {
    connection.sender.send(message).map_err(|_| "the client hung up".into())
}

struct Server {
    documents: HashMap<Uri, Document>,
    outbox: Vec<Message>,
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
                    let doc = Document::new(&p.text_document.uri, p.text_document.text, p.text_document.version);
                    self.publish(&p.text_document.uri, &doc);
                    self.documents.insert(p.text_document.uri, doc);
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
                let doc = Document::new(&uri, text, p.text_document.version);
                self.publish(&uri, &doc);
                self.documents.insert(uri, doc);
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

    fn publish(&mut self, uri: &Uri, doc: &Document) {
        let diagnostics = doc.diagnostics.iter().map(|d| to_lsp(uri, doc, d)).collect();
        let params = PublishDiagnosticsParams { uri: uri.clone(), diagnostics, version: Some(doc.version) };
        self.outbox.push(Message::Notification(Notification::new(PublishDiagnostics::METHOD.into(), params)));
    }

    fn request(&mut self, r: Request) -> Response {
        let id = r.id.clone();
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
