//! A framing guard between stdio and tower-lsp-server.
//!
//! tower-lsp-server stops reading stdin at the first message it cannot
//! decode (tokio-util's `FramedRead` ends the stream after a decoder
//! error), so one malformed message would end the server. This layer reads
//! the frames itself and hands tower-lsp only messages it can decode; for
//! the others it answers with the JSON-RPC error itself, between two of
//! tower-lsp's own frames on stdout:
//!
//! - a body that is not UTF-8 or not JSON: `-32700` (parse error), id null;
//! - JSON that is not a JSON-RPC 2.0 request, notification or response:
//!   `-32600` (invalid request), with the message's id when it has one;
//! - a header block without `Content-Length`, or with one that is not a
//!   number or above [`MAX_BODY_BYTES`]: `-32700`, then the bytes up to the
//!   next `Content-Length` are skipped.
//!
//! A body cut short swallows the start of the next message, which then
//! fails to parse; reading resumes at the following `Content-Length`.

use std::time::Duration;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::sync::mpsc;
use tower_lsp_server::jsonrpc;

/// Bodies larger than this are refused (and skipped) unread.
pub const MAX_BODY_BYTES: usize = 512 << 20;
/// A header block longer than this is garbage.
const MAX_HEADER_BYTES: usize = 8 << 10;
const CONTENT_LENGTH: &[u8] = b"Content-Length";

/// Runs the server behind the guard on `stdin`/`stdout` until the client
/// sends `exit` or closes stdin.
pub async fn serve_guarded<I, O, F, Fut>(stdin: I, stdout: O, serve: F)
where
    I: AsyncRead + Unpin + Send + 'static,
    O: AsyncWrite + Unpin + Send + 'static,
    F: FnOnce(tokio::io::DuplexStream, tokio::io::DuplexStream) -> Fut,
    Fut: std::future::Future<Output = ()>,
{
    let (server_in, guard_in) = tokio::io::duplex(1 << 20);
    let (guard_out, server_out) = tokio::io::duplex(1 << 20);
    let (errors_tx, errors_rx) = mpsc::unbounded_channel();
    tokio::spawn(pump_input(stdin, guard_in, errors_tx));
    let output = tokio::spawn(pump_output(guard_out, stdout, errors_rx));
    serve(server_in, server_out).await;
    // tower-lsp has flushed its last frame into the pipe and dropped its
    // end: the output pump drains it and stops.
    let _ = tokio::time::timeout(Duration::from_secs(2), output).await;
}

fn error_response(id: jsonrpc::Id, code: jsonrpc::ErrorCode, detail: &str) -> Vec<u8> {
    let error = jsonrpc::Error {
        code,
        message: format!("{}: {detail}", code.description()).into(),
        data: None,
    };
    let response = jsonrpc::Response::from_error(id, error);
    let body = serde_json::to_vec(&response).unwrap_or_default();
    frame(&body)
}

fn frame(body: &[u8]) -> Vec<u8> {
    let mut out = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
    out.extend_from_slice(body);
    out
}

/// Whether tower-lsp can decode `body`; the error to answer otherwise.
fn check_body(body: &[u8]) -> Result<(), Vec<u8>> {
    let Ok(text) = std::str::from_utf8(body) else {
        return Err(error_response(
            jsonrpc::Id::Null,
            jsonrpc::ErrorCode::ParseError,
            "the body is not UTF-8",
        ));
    };
    if serde_json::from_str::<jsonrpc::Request>(text).is_ok()
        || serde_json::from_str::<jsonrpc::Response>(text).is_ok()
    {
        return Ok(());
    }
    let value: serde_json::Value = match serde_json::from_str(text) {
        Ok(value) => value,
        Err(error) => {
            return Err(error_response(
                jsonrpc::Id::Null,
                jsonrpc::ErrorCode::ParseError,
                &error.to_string(),
            ));
        }
    };
    let id = match value.get("id") {
        Some(serde_json::Value::Number(n)) => {
            n.as_i64().map_or(jsonrpc::Id::Null, jsonrpc::Id::Number)
        }
        Some(serde_json::Value::String(s)) => jsonrpc::Id::String(s.clone()),
        _ => jsonrpc::Id::Null,
    };
    Err(error_response(
        id,
        jsonrpc::ErrorCode::InvalidRequest,
        "not a JSON-RPC 2.0 request, notification or response",
    ))
}

/// The value of `Content-Length` in a header block (names are
/// case-insensitive, as in HTTP); other headers are ignored.
fn content_length(headers: &[u8]) -> Option<usize> {
    let text = std::str::from_utf8(headers).ok()?;
    text.split("\r\n").find_map(|line| {
        let (name, value) = line.split_once(':')?;
        name.trim()
            .eq_ignore_ascii_case("content-length")
            .then(|| value.trim().parse().ok())?
    })
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

async fn pump_input<I: AsyncRead + Unpin>(
    mut stdin: I,
    mut server: tokio::io::DuplexStream,
    errors: mpsc::UnboundedSender<Vec<u8>>,
) {
    // Unread input is `buf[at..]`; consumed bytes are dropped before each
    // read, so a burst of small messages costs no copying per message.
    let mut buf: Vec<u8> = Vec::with_capacity(64 << 10);
    let mut at = 0;
    let mut chunk = vec![0u8; 64 << 10];
    macro_rules! read_more {
        () => {{
            buf.drain(..at);
            at = 0;
            match stdin.read(&mut chunk).await {
                Ok(0) | Err(_) => return,
                Ok(n) => buf.extend_from_slice(&chunk[..n]),
            }
        }};
    }
    let mut resync = false;
    loop {
        if resync {
            match find(&buf[at..], CONTENT_LENGTH) {
                Some(skip) => {
                    at += skip;
                    resync = false;
                }
                None => {
                    // Keep a tail that may be the start of the header name.
                    let keep = (buf.len() - at).min(CONTENT_LENGTH.len() - 1);
                    at = buf.len() - keep;
                    read_more!();
                    continue;
                }
            }
        }
        let Some(end) = find(&buf[at..], b"\r\n\r\n") else {
            if buf.len() - at > MAX_HEADER_BYTES {
                let _ = errors.send(error_response(
                    jsonrpc::Id::Null,
                    jsonrpc::ErrorCode::ParseError,
                    "a header block without an end",
                ));
                at += 1;
                resync = true;
                continue;
            }
            read_more!();
            continue;
        };
        let length = content_length(&buf[at..at + end]);
        at += end + 4;
        let Some(length) = length.filter(|&n| n <= MAX_BODY_BYTES) else {
            let detail = match length {
                None => "no valid Content-Length header".to_owned(),
                Some(n) => format!("a body of {n} bytes is over the limit"),
            };
            let _ = errors.send(error_response(
                jsonrpc::Id::Null,
                jsonrpc::ErrorCode::ParseError,
                &detail,
            ));
            resync = true;
            continue;
        };
        while buf.len() - at < length {
            read_more!();
        }
        let body = &buf[at..at + length];
        match check_body(body) {
            Ok(()) => {
                let header = format!("Content-Length: {length}\r\n\r\n");
                if server.write_all(header.as_bytes()).await.is_err()
                    || server.write_all(body).await.is_err()
                {
                    return; // The server has stopped (after `exit`).
                }
            }
            Err(response) => {
                let _ = errors.send(response);
                // A body cut short leaves the rest of a message behind.
                resync = true;
            }
        }
        at += length;
    }
}

/// Copies tower-lsp's frames to stdout whole, and the guard's error
/// responses between them.
async fn pump_output<O: AsyncWrite + Unpin>(
    mut server: tokio::io::DuplexStream,
    mut stdout: O,
    mut errors: mpsc::UnboundedReceiver<Vec<u8>>,
) {
    let mut buf: Vec<u8> = Vec::with_capacity(64 << 10);
    let mut chunk = vec![0u8; 64 << 10];
    let mut errors_open = true;
    loop {
        // Whole frames first: tower-lsp writes well-formed ones.
        while let Some(end) = find(&buf, b"\r\n\r\n") {
            let Some(length) = content_length(&buf[..end]) else {
                // Not expected from tower-lsp; pass the bytes on.
                let _ = stdout.write_all(&buf).await;
                buf.clear();
                break;
            };
            if buf.len() < end + 4 + length {
                break;
            }
            let frame: Vec<u8> = buf.drain(..end + 4 + length).collect();
            if stdout.write_all(&frame).await.is_err() {
                return;
            }
        }
        let _ = stdout.flush().await;
        tokio::select! {
            read = server.read(&mut chunk) => match read {
                Ok(0) | Err(_) => {
                    let _ = stdout.write_all(&buf).await;
                    let _ = stdout.flush().await;
                    return;
                }
                Ok(n) => buf.extend_from_slice(&chunk[..n]),
            },
            error = errors.recv(), if errors_open => match error {
                // Between frames: `buf` holds at most a partial frame that
                // is not on stdout yet.
                Some(response) => {
                    if stdout.write_all(&response).await.is_err() {
                        return;
                    }
                }
                None => errors_open = false,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bodies_are_checked_like_tower_lsp_decodes_them() {
        let ok = br#"{"jsonrpc":"2.0","id":1,"method":"shutdown"}"#;
        assert!(check_body(ok).is_ok());
        assert!(check_body(br#"{"jsonrpc":"2.0","method":"exit"}"#).is_ok());
        assert!(check_body(br#"{"jsonrpc":"2.0","id":3,"result":null}"#).is_ok());
        let text =
            |r: Result<(), Vec<u8>>| String::from_utf8(r.expect_err("refused")).expect("utf-8");
        assert!(text(check_body(b"\xff\xfe")).contains("-32700"));
        assert!(text(check_body(b"{not json")).contains("-32700"));
        let invalid = text(check_body(br#"{"jsonrpc":"1.0","id":7,"method":"x"}"#));
        assert!(
            invalid.contains("-32600") && invalid.contains(r#""id":7"#),
            "{invalid}"
        );
        assert!(text(check_body(b"[1,2]")).contains("-32600"));
    }

    #[test]
    fn content_length_is_read_case_insensitively() {
        assert_eq!(content_length(b"Content-Length: 12"), Some(12));
        assert_eq!(
            content_length(b"content-type: x\r\ncontent-length:3"),
            Some(3)
        );
        assert_eq!(content_length(b"Content-Type: x"), None);
        assert_eq!(content_length(b"Content-Length: -1"), None);
    }
}
