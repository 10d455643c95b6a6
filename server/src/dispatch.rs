//! Handler isolation (STYLE.md, "Keeping the server robust"): compiler work
//! runs on tokio's blocking pool inside `catch_unwind`, so a panic becomes
//! an error response and a log line, and the message loop never blocks.
//! After rust-analyzer's `handlers/dispatch.rs` and ty's `server/api.rs`.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};
use tower_lsp_server::jsonrpc;

/// What a panic said, for the log and the error response.
pub fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic with no message".to_owned()
    }
}

/// Runs `f` here, turning a panic into an `InternalError` naming `what`.
pub fn catch<T>(what: &str, f: impl FnOnce() -> T) -> jsonrpc::Result<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| internal_error(what, &*payload))
}

/// Runs `f` on the blocking pool, turning a panic into an `InternalError`.
pub async fn blocking<T: Send + 'static>(
    what: &'static str,
    f: impl FnOnce() -> T + Send + 'static,
) -> jsonrpc::Result<T> {
    match tokio::task::spawn_blocking(move || catch(what, f)).await {
        Ok(result) => result,
        Err(join) => Err(jsonrpc::Error {
            code: jsonrpc::ErrorCode::InternalError,
            message: format!("{what} did not finish: {join}").into(),
            data: None,
        }),
    }
}

fn internal_error(what: &str, payload: &(dyn Any + Send)) -> jsonrpc::Error {
    let message = format!("internal error in {what}: {}", panic_message(payload));
    // stderr is the log; stdout carries only protocol traffic.
    eprintln!("causa lsp: {message}");
    jsonrpc::Error {
        code: jsonrpc::ErrorCode::InternalError,
        message: message.into(),
        data: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_panic_becomes_an_internal_error() {
        let result: jsonrpc::Result<u32> = blocking("hover", || panic!("boom")).await;
        let error = result.expect_err("the panic is caught");
        assert_eq!(error.code, jsonrpc::ErrorCode::InternalError);
        assert!(error.message.contains("hover"), "{}", error.message);
        assert!(error.message.contains("boom"), "{}", error.message);
        assert_eq!(blocking("hover", || 7).await.ok(), Some(7));
    }
}
