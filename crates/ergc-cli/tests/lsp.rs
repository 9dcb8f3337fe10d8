//! `ergc lsp` driven as an editor drives it: spawn the binary, speak JSON-RPC over its stdio
//! (initialize, didOpen, didChange, hover, definition, references, documentSymbol, formatting,
//! codeAction, shutdown, exit) and snapshot the replies.
//!
//! The document has a U+FEFF (3 bytes in UTF-8, 1 unit in UTF-16) before a misspelt region, so
//! the diagnostic's column, the code action's edit and the incremental change all exercise the
//! byte ↔ UTF-16 conversion; a second document has a NUL byte after `é😀` in a comment.

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::time::Duration;

use serde_json::{json, Value};

struct Client {
    child: Child,
    stdin: ChildStdin,
    messages: Receiver<Value>,
    next_id: i64,
}

impl Client {
    fn start() -> Client {
        let mut child = Command::new(env!("CARGO_BIN_EXE_ergc"))
            .arg("lsp")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn ergc lsp");
        let stdin = child.stdin.take().unwrap();
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let (tx, messages) = mpsc::channel();
        std::thread::spawn(move || loop {
            let mut length = None;
            loop {
                let mut line = String::new();
                if stdout.read_line(&mut line).unwrap_or(0) == 0 {
                    return;
                }
                let line = line.trim_end();
                if line.is_empty() {
                    break;
                }
                if let Some(v) = line.strip_prefix("Content-Length: ") {
                    length = v.parse::<usize>().ok();
                }
            }
            let mut body = vec![0; length.expect("a Content-Length header")];
            stdout.read_exact(&mut body).unwrap();
            if tx.send(serde_json::from_slice(&body).unwrap()).is_err() {
                return;
            }
        });
        Client { child, stdin, messages, next_id: 1 }
    }

    fn send(&mut self, message: Value) {
        let body = serde_json::to_string(&message).unwrap();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).unwrap();
        self.stdin.flush().unwrap();
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({"jsonrpc": "2.0", "method": method, "params": params}));
    }

    fn receive(&self) -> Value {
        self.messages.recv_timeout(Duration::from_secs(20)).expect("a message from ergc lsp within 20 s")
    }

    /// Sends a request and returns its result (notifications that arrive first are dropped).
    fn request(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        self.send(json!({"jsonrpc": "2.0", "id": id, "method": method, "params": params}));
        loop {
            let m = self.receive();
            if m["id"] == json!(id) {
                assert!(m.get("error").is_none(), "{method} failed: {m}");
                return m["result"].clone();
            }
        }
    }

    /// The next `publishDiagnostics` notification.
    fn diagnostics(&self) -> Value {
        loop {
            let m = self.receive();
            if m["method"] == "textDocument/publishDiagnostics" {
                return m["params"].clone();
            }
        }
    }
}

const URI: &str = "file:///work/missions/demo.stl";

/// Line 8 (0-based 7) has U+FEFF before `arna`.
const TEXT: &str = "\
// Démo 😀: reach the goal, keep off the rock
plant double_integrator { dim = 2, kp = -6, kd = -4, start = (0, 0) }
simulate { dt = 0.01, horizon = 40 }
region goal = circle((5, 2), 0.5)
region arena = circle((2.5, 1), 8)
obstacle rock = circle((2.5, -1), 0.6)
let reach = F[5, 30] in(goal)
spec reach & G[0, 40] in(\u{FEFF}arna)
";

fn at(line: u32, character: u32) -> Value {
    json!({"textDocument": {"uri": URI}, "position": {"line": line, "character": character}})
}

fn pretty(v: &Value) -> String {
    serde_json::to_string_pretty(v).unwrap()
}

#[test]
fn an_editor_session() {
    let mut c = Client::start();
    let init = c.request("initialize", json!({"processId": null, "rootUri": null, "capabilities": {}}));
    insta::assert_snapshot!("initialize", pretty(&init));
    c.notify("initialized", json!({}));

    c.notify("textDocument/didOpen", json!({"textDocument": {"uri": URI, "languageId": "ergc", "version": 1, "text": TEXT}}));
    let published = c.diagnostics();
    // `arna` starts at byte 28 of its line (after the 3-byte U+FEFF) but at UTF-16 column 26.
    let unknown = published["diagnostics"].as_array().unwrap().iter().find(|d| d["code"] == "E0201").expect("E0201 for `arna`");
    assert_eq!(unknown["range"]["start"], json!({"line": 7, "character": 26}));
    insta::assert_snapshot!("diagnostics_on_open", pretty(&published));

    let actions = c.request(
        "textDocument/codeAction",
        json!({"textDocument": {"uri": URI}, "range": {"start": {"line": 7, "character": 27}, "end": {"line": 7, "character": 27}}, "context": {"diagnostics": []}}),
    );
    insta::assert_snapshot!("code_action_did_you_mean", pretty(&actions));

    // Apply the fix as an editor would: an incremental change at the action's range.
    let edit = actions[0]["edit"]["changes"][URI][0].clone();
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": URI, "version": 2}, "contentChanges": [{"range": edit["range"], "text": edit["newText"]}]}),
    );
    let published = c.diagnostics();
    // Clean for the front end and for the compiler's checks (the same front door as `ergc check`).
    assert_eq!(published, json!({"uri": URI, "diagnostics": [], "version": 2}));

    // Hover: a region, a formula of each kind, a compiled task.
    let goal_use = c.request("textDocument/hover", at(6, 25));
    insta::assert_snapshot!("hover_region", pretty(&goal_use));
    let task = c.request("textDocument/hover", at(6, 12));
    insta::assert_snapshot!("hover_task", pretty(&task));
    let state = c.request("textDocument/hover", at(7, 23));
    insta::assert_snapshot!("hover_state", pretty(&state));

    let definition = c.request("textDocument/definition", at(7, 6));
    assert_eq!(definition, json!({"uri": URI, "range": {"start": {"line": 6, "character": 4}, "end": {"line": 6, "character": 9}}}));
    let references = c.request(
        "textDocument/references",
        json!({"textDocument": {"uri": URI}, "position": {"line": 3, "character": 8}, "context": {"includeDeclaration": true}}),
    );
    assert_eq!(
        references,
        json!([
            {"uri": URI, "range": {"start": {"line": 3, "character": 7}, "end": {"line": 3, "character": 11}}},
            {"uri": URI, "range": {"start": {"line": 6, "character": 24}, "end": {"line": 6, "character": 28}}},
        ])
    );

    let symbols = c.request("textDocument/documentSymbol", json!({"textDocument": {"uri": URI}}));
    insta::assert_snapshot!("document_symbols", pretty(&symbols));

    let formatting =
        c.request("textDocument/formatting", json!({"textDocument": {"uri": URI}, "options": {"tabSize": 4, "insertSpaces": true}}));
    insta::assert_snapshot!("formatting", pretty(&formatting));

    // A full-text change that does not parse: one E0101, and no formatting edit.
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": URI, "version": 3}, "contentChanges": [{"text": "spec F[0, 1 in(goal)\n"}]}),
    );
    let published = c.diagnostics();
    assert_eq!(published["diagnostics"][0]["code"], "E0101");
    let formatting =
        c.request("textDocument/formatting", json!({"textDocument": {"uri": URI}, "options": {"tabSize": 4, "insertSpaces": true}}));
    assert_eq!(formatting, Value::Null);

    // A NUL byte after `é😀` in a comment: E0104 at UTF-16 column 6 (byte 9).
    let nul_uri = "file:///work/missions/nul.stl";
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": nul_uri, "languageId": "ergc", "version": 1, "text": "// é😀\u{0}\nspec true\n"}}),
    );
    let published = c.diagnostics();
    assert_eq!(published["diagnostics"][0]["code"], "E0104");
    assert_eq!(published["diagnostics"][0]["range"]["start"], json!({"line": 0, "character": 6}));

    // An unknown method is an error reply, not a crash.
    c.send(json!({"jsonrpc": "2.0", "id": 99, "method": "textDocument/rename", "params": {}}));
    loop {
        let m = c.receive();
        if m["id"] == 99 {
            assert_eq!(m["error"]["code"], -32601);
            break;
        }
    }

    let shutdown = c.request("shutdown", Value::Null);
    assert_eq!(shutdown, Value::Null);
    c.notify("exit", Value::Null);
    drop(c.stdin);
    let status = c.child.wait().unwrap();
    assert!(status.success(), "ergc lsp exited with {status}");
}

impl Client {
    /// Raw bytes on the server's stdin.
    fn raw(&mut self, bytes: &[u8]) {
        self.stdin.write_all(bytes).unwrap();
        self.stdin.flush().unwrap();
    }

    /// The next message with `id` (others dropped).
    fn reply(&self, id: Value) -> Value {
        loop {
            let m = self.receive();
            if m["id"] == id {
                return m;
            }
        }
    }

    fn initialize(&mut self) {
        self.request("initialize", json!({"capabilities": {}}));
        self.notify("initialized", json!({}));
    }
}

/// Framing attacks get error replies and the server goes on (docs/reliability.md#8-limits):
/// a non-numeric length, a missing length, a lone surrogate escape, a request after
/// `shutdown`; and a declared length of 10¹² bytes (which used to abort allocating it) is
/// skipped without being stored.
#[test]
fn bad_framing_is_answered_not_fatal() {
    let mut c = Client::start();
    c.initialize();
    let frame = |body: &str| format!("Content-Length: {}\r\n\r\n{body}", body.len());
    c.raw(b"Content-Length: lots\r\n\r\n");
    assert_eq!(c.reply(Value::Null)["error"]["code"], -32700);
    c.raw(b"Content-Type: application/json\r\n\r\n");
    assert_eq!(c.reply(Value::Null)["error"]["code"], -32700);
    c.raw(frame(r#"{"jsonrpc":"2.0","id":5,"method":"textDocument/hover","params":{"textDocument":{"uri":"file:///a\ud800.stl"},"position":{"line":0,"character":0}}}"#).as_bytes());
    assert_eq!(c.reply(Value::Null)["error"]["code"], -32700);
    // Still serving.
    c.send(json!({"jsonrpc": "2.0", "id": 6, "method": "textDocument/rename", "params": {}}));
    assert_eq!(c.reply(json!(6))["error"]["code"], -32601);
    assert_eq!(c.request("shutdown", Value::Null), Value::Null);
    // After shutdown: an error reply, not an exit.
    c.send(json!({"jsonrpc": "2.0", "id": 7, "method": "textDocument/hover", "params": {}}));
    assert_eq!(c.reply(json!(7))["error"]["code"], -32600);
    // The huge frame: read to the end of input and discarded, answered, and a clean exit.
    c.raw(b"Content-Length: 1000000000000\r\n\r\n{\"jsonrpc\":\"2.0\"");
    let Client { mut child, stdin, messages, .. } = c;
    drop(stdin);
    let m = messages.recv_timeout(Duration::from_secs(20)).expect("an error reply to the huge frame");
    assert_eq!(m["error"]["code"], -32600, "{m}");
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "ergc lsp exited with {status}");
}

/// Two broken items (line 3: a shape without its `,`; line 5: an expression cut short): each
/// gets its E0101 and nothing else is reported (`rock`, declared by a broken item, is not
/// "unknown"); hover, definitions, references and the outline still answer for the items that
/// parse; formatting refuses the file rather than drop the broken items.
#[test]
fn a_broken_item_does_not_blind_the_editor() {
    const BROKEN: &str = "\
// two typos
plant double_integrator { dim = 2, kp = -6, kd = -4, start = (0, 0) }
region goal = circle((5, 2), 0.5)
obstacle rock = circle((2.5, -1) 0.6)
let reach = F[5, 30] in(goal)
param speed = 2 *
spec reach & G[0, 40] out(rock)
";
    let mut c = Client::start();
    c.initialize();
    c.notify("textDocument/didOpen", json!({"textDocument": {"uri": URI, "languageId": "ergc", "version": 1, "text": BROKEN}}));
    let published = c.diagnostics();
    let found: Vec<(String, Value)> = published["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| (d["code"].as_str().unwrap().to_string(), d["range"]["start"].clone()))
        .collect();
    assert_eq!(
        found,
        [("E0101".to_string(), json!({"line": 3, "character": 33})), ("E0101".to_string(), json!({"line": 6, "character": 0}))],
        "{}",
        pretty(&published)
    );

    // Hover on `goal` in the `let` (after the first broken item): the region's declaration (its
    // shape needs a checked mission, which a file with errors has not).
    let hover = c.request("textDocument/hover", at(4, 25));
    let text = hover["contents"]["value"].as_str().unwrap_or_default();
    assert!(text.starts_with("```ergc\nregion goal = circle((5, 2), 0.5)\n```"), "{}", pretty(&hover));
    // Go to the definition of `reach` from the spec (after the second broken item).
    let definition = c.request("textDocument/definition", at(6, 6));
    assert_eq!(definition, json!({"uri": URI, "range": {"start": {"line": 4, "character": 4}, "end": {"line": 4, "character": 9}}}));
    let references = c.request(
        "textDocument/references",
        json!({"textDocument": {"uri": URI}, "position": {"line": 2, "character": 8}, "context": {"includeDeclaration": true}}),
    );
    assert_eq!(
        references,
        json!([
            {"uri": URI, "range": {"start": {"line": 2, "character": 7}, "end": {"line": 2, "character": 11}}},
            {"uri": URI, "range": {"start": {"line": 4, "character": 24}, "end": {"line": 4, "character": 28}}},
        ])
    );
    let symbols = c.request("textDocument/documentSymbol", json!({"textDocument": {"uri": URI}}));
    let names: Vec<&str> = symbols.as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["plant double_integrator", "goal", "reach", "spec"]);
    let formatting =
        c.request("textDocument/formatting", json!({"textDocument": {"uri": URI}, "options": {"tabSize": 4, "insertSpaces": true}}));
    assert_eq!(formatting, Value::Null);

    assert_eq!(c.request("shutdown", Value::Null), Value::Null);
    c.notify("exit", Value::Null);
    drop(c.stdin);
    assert!(c.child.wait().unwrap().success());
}
