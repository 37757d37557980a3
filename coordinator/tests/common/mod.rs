//! Helpers of the tests that talk to the real gRPC server.

#![allow(clippy::unwrap_used, dead_code)]

use actaim_coordinator::{Campaign, Shared, serve};

/// Serves `campaign` on a loopback port behind the token "secret"; returns
/// its URL and the sender that stops it.
pub async fn serve_on_loopback(campaign: Campaign) -> (String, tokio::sync::oneshot::Sender<()>) {
    let shared = Shared::new(campaign);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(serve(listener, shared, Some("secret".into()), async {
        let _ = rx.await;
    }));
    (url, tx)
}

/// `msg` with the token.
pub fn authed<T>(msg: T) -> tonic::Request<T> {
    let mut r = tonic::Request::new(msg);
    r.metadata_mut()
        .insert("authorization", "Bearer secret".parse().unwrap());
    r
}
