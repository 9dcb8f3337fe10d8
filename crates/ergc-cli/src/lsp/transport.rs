//! The stdio transport of `ergc lsp`: LSP base-protocol frames (`Content-Length: N\r\n\r\n`
//! and N bytes of JSON-RPC), read with bounds so that no input can make the server allocate
//! without limit or exit (docs/reliability.md#8-limits).
//!
//! - A frame longer than [`MAX_FRAME`] is skipped without being stored (its bytes are read and
//!   discarded) and answered with a JSON-RPC error (id `null`, code −32600).
//! - A header line longer than [`MAX_HEADER_LINE`], a header block without `Content-Length`, or
//!   a length that is not a number is bad framing: answered with an error (−32700), and reading
//!   resumes at the next header block.
//! - A body that is not a JSON-RPC message — not JSON, or JSON with a lone UTF-16 surrogate
//!   escape (`"\ud800"`), which has no UTF-8 form — is answered with an error (−32700; −32600
//!   with the request's id when the JSON parses but is not a message).
//!
//! The server itself ([`super::run`]) sees only well-formed messages, through the same
//! [`Connection`] an in-memory test uses.

use std::io::{self, BufRead, Read, Write};
use std::sync::Mutex;
use std::thread::JoinHandle;

use lsp_server::{Connection, Message};

/// The largest frame read: 128 MiB (a 64 MiB document, the editor's limit and `ergc check`'s,
/// with room for JSON escapes).
pub const MAX_FRAME: u64 = 128 << 20;

/// The longest header line read.
pub const MAX_HEADER_LINE: u64 = 8 << 10;

/// What one read gives.
#[derive(Debug)]
pub enum Frame {
    /// A message.
    Message(Message),
    /// A frame that could not be used: the error to answer with (JSON-RPC code, message, and
    /// the request's id when it could be read).
    Bad {
        /// JSON-RPC error code.
        code: i32,
        /// Why.
        message: String,
        /// The request's id, when the body parsed as JSON with one.
        id: Option<serde_json::Value>,
    },
    /// The input ended.
    End,
}

fn bad(code: i32, message: impl Into<String>) -> Frame {
    Frame::Bad { code, message: message.into(), id: None }
}

/// Reads one line of at most [`MAX_HEADER_LINE`] bytes (the rest of a longer line is
/// consumed and the line reported as too long). `None` at the end of input.
fn header_line(r: &mut impl BufRead) -> io::Result<Option<Result<String, ()>>> {
    let mut line = Vec::new();
    let n = r.by_ref().take(MAX_HEADER_LINE).read_until(b'\n', &mut line)?;
    if n == 0 {
        return Ok(None);
    }
    if line.last() != Some(&b'\n') && n as u64 == MAX_HEADER_LINE {
        // Discard the rest of the line, however long, without storing it.
        loop {
            let buf = r.fill_buf()?;
            if buf.is_empty() {
                break;
            }
            match buf.iter().position(|b| *b == b'\n') {
                Some(i) => {
                    r.consume(i + 1);
                    break;
                }
                None => {
                    let k = buf.len();
                    r.consume(k);
                }
            }
        }
        return Ok(Some(Err(())));
    }
    Ok(Some(Ok(String::from_utf8_lossy(&line).trim_end_matches(['\r', '\n']).to_string())))
}

/// Reads the next frame. Guarantees: at most [`MAX_FRAME`] + a few header lines of memory per
/// call whatever the input; every byte of the input is consumed by exactly one call.
pub fn read_frame(r: &mut impl BufRead) -> io::Result<Frame> {
    let mut length: Option<Result<u64, String>> = None;
    let mut any = false;
    loop {
        let Some(line) = header_line(r)? else {
            return Ok(if any { bad(-32700, "the input ended inside a header") } else { Frame::End });
        };
        any = true;
        let line = match line {
            Ok(l) => l,
            // Answered at once: the next call resynchronises on the lines that follow (a frame
            // whose headers come after the long line is then read as usual).
            Err(()) => return Ok(bad(-32700, format!("a header line is longer than {MAX_HEADER_LINE} bytes"))),
        };
        if line.is_empty() {
            break;
        }
        if let Some((name, value)) = line.split_once(':') {
            if name.trim().eq_ignore_ascii_case("content-length") {
                length = Some(value.trim().parse::<u64>().map_err(|_| value.trim().to_string()));
            }
        }
    }
    let n = match length {
        None => return Ok(bad(-32700, "a header without Content-Length")),
        Some(Err(v)) => return Ok(bad(-32700, format!("Content-Length `{v}` is not a byte count"))),
        Some(Ok(n)) => n,
    };
    if n > MAX_FRAME {
        io::copy(&mut r.by_ref().take(n), &mut io::sink())?;
        return Ok(bad(-32600, format!("a message of {n} bytes is over the {} MiB limit", MAX_FRAME >> 20)));
    }
    let mut body = Vec::with_capacity(n as usize);
    r.by_ref().take(n).read_to_end(&mut body)?;
    if (body.len() as u64) < n {
        return Ok(bad(-32700, "the input ended inside a message"));
    }
    match serde_json::from_slice::<Message>(&body) {
        Ok(m) => Ok(Frame::Message(m)),
        Err(e) => {
            let id = serde_json::from_slice::<serde_json::Value>(&body)
                .ok()
                .and_then(|v| v.get("id").cloned())
                .filter(|id| id.is_number() || id.is_string());
            let code = if id.is_some() { -32600 } else { -32700 };
            Ok(Frame::Bad { code, message: format!("not a JSON-RPC message: {e}"), id })
        }
    }
}

/// Writes one message as a frame.
fn write_frame(w: &Mutex<io::Stdout>, message: &Message) -> io::Result<()> {
    let stdout = w.lock().unwrap_or_else(|e| e.into_inner());
    let mut out = stdout.lock();
    message.write(&mut out)?;
    out.flush()
}

/// The error reply to a bad frame, written directly (its id may be `null`, which
/// `lsp_server::RequestId` cannot hold).
fn write_error(w: &Mutex<io::Stdout>, code: i32, message: &str, id: Option<serde_json::Value>) -> io::Result<()> {
    let reply =
        serde_json::json!({ "jsonrpc": "2.0", "id": id.unwrap_or(serde_json::Value::Null), "error": { "code": code, "message": message } });
    let text = reply.to_string();
    let stdout = w.lock().unwrap_or_else(|e| e.into_inner());
    let mut out = stdout.lock();
    write!(out, "Content-Length: {}\r\n\r\n{text}", text.len())?;
    out.flush()
}

/// The server's end of a stdio connection, and the reader and writer threads to join after
/// the server returns and the connection is dropped.
pub fn stdio() -> (Connection, JoinHandle<io::Result<()>>, JoinHandle<io::Result<()>>) {
    let (server, client) = Connection::memory();
    let stdout: &'static Mutex<io::Stdout> = Box::leak(Box::new(Mutex::new(io::stdout())));
    let Connection { sender: to_server, receiver: from_server } = client;
    let reader = std::thread::Builder::new()
        .name("lsp-reader".into())
        .spawn(move || {
            let stdin = io::stdin();
            let mut input = stdin.lock();
            loop {
                match read_frame(&mut input)? {
                    Frame::Message(m) => {
                        let exit = matches!(&m, Message::Notification(n) if n.method == "exit");
                        if to_server.send(m).is_err() || exit {
                            return Ok(());
                        }
                    }
                    Frame::Bad { code, message, id } => write_error(stdout, code, &message, id)?,
                    Frame::End => return Ok(()),
                }
            }
        })
        .expect("start the LSP reader thread");
    let writer = std::thread::Builder::new()
        .name("lsp-writer".into())
        .spawn(move || {
            for m in from_server {
                write_frame(stdout, &m)?;
            }
            Ok(())
        })
        .expect("start the LSP writer thread");
    (server, reader, writer)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(input: &[u8]) -> Vec<String> {
        let mut r = io::BufReader::new(input);
        let mut out = Vec::new();
        loop {
            match read_frame(&mut r).unwrap() {
                Frame::End => return out,
                Frame::Message(Message::Request(q)) => out.push(format!("request {}", q.method)),
                Frame::Message(Message::Notification(n)) => out.push(format!("notification {}", n.method)),
                Frame::Message(Message::Response(_)) => out.push("response".into()),
                Frame::Bad { code, id, .. } => out.push(format!("bad {code} {id:?}")),
            }
        }
    }

    fn frame(body: &str) -> String {
        format!("Content-Length: {}\r\n\r\n{body}", body.len())
    }

    #[test]
    fn bad_frames_are_answered_and_reading_goes_on() {
        let ok = frame(r#"{"jsonrpc":"2.0","id":1,"method":"shutdown"}"#);
        // A huge declared length: skipped without allocating (the input simply ends).
        assert_eq!(frames(format!("{ok}Content-Length: 1000000000000\r\n\r\n{{}}").as_bytes()), ["request shutdown", "bad -32600 None"]);
        // A length that is not a number, then a good frame.
        assert_eq!(frames(format!("Content-Length: lots\r\n\r\n{ok}").as_bytes()), ["bad -32700 None", "request shutdown"]);
        // No Content-Length at all.
        assert_eq!(frames(format!("Content-Type: x\r\n\r\n{ok}").as_bytes()), ["bad -32700 None", "request shutdown"]);
        // A header line of 100 kB.
        let long = format!("X-Pad: {}\r\n{ok}", "a".repeat(100_000));
        assert_eq!(frames(long.as_bytes()), ["bad -32700 None", "request shutdown"]);
        // A lone surrogate escape: not a message (serde_json refuses it), but the id is read.
        let lone = frame(r#"{"jsonrpc":"2.0","id":7,"method":"textDocument/hover","params":{"x":"\ud800"}}"#);
        assert_eq!(frames(format!("{lone}{ok}").as_bytes()), ["bad -32700 None", "request shutdown"]);
        // Valid JSON that is no message, with an id.
        assert_eq!(
            frames(format!("{}{ok}", frame(r#"{"id":3,"nonsense":true}"#)).as_bytes()),
            ["bad -32600 Some(Number(3))", "request shutdown"]
        );
        // Not JSON; a body cut short by the end of input.
        assert_eq!(frames(format!("{}Content-Length: 50\r\n\r\n{{", frame("{]")).as_bytes()), ["bad -32700 None", "bad -32700 None"]);
    }
}
