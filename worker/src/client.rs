//! The worker's side of the gRPC API: one connection, the bearer token on
//! every call, and retries with backoff while the coordinator is away.

use std::future::Future;
use std::time::Duration;

use actaim_proto::v1::coordinator_client::CoordinatorClient;
use tonic::codegen::InterceptedService;
use tonic::service::Interceptor;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Endpoint};
use tonic::{Code, Request, Status};

use crate::error::{Error, Result};

/// Adds `authorization: Bearer <token>` to every call.
#[derive(Clone)]
pub struct Token(Option<tonic::metadata::MetadataValue<tonic::metadata::Ascii>>);

impl Interceptor for Token {
    fn call(&mut self, mut req: Request<()>) -> std::result::Result<Request<()>, Status> {
        if let Some(v) = &self.0 {
            req.metadata_mut().insert("authorization", v.clone());
        }
        Ok(req)
    }
}

/// The client type.
pub type Client = CoordinatorClient<InterceptedService<Channel, Token>>;

/// What a client needs besides the coordinator's URL.
#[derive(Clone, Debug, Default)]
pub struct Access {
    /// Bearer token (None: the coordinator runs without one).
    pub token: Option<String>,
    /// The cluster CA's certificate (PEM) that an `https://` coordinator's
    /// certificate must chain to (`actaim cluster init` makes both).
    pub ca_pem: Option<Vec<u8>>,
}

/// The channel settings for `url`: TLS against `ca_pem` for `https://`,
/// plaintext for `http://`. A mismatch is an error rather than a silent
/// plaintext connection: tonic would skip TLS for `http://` even with a CA.
pub fn endpoint(url: &str, ca_pem: Option<&[u8]>) -> Result<Endpoint> {
    let endpoint = Endpoint::from_shared(url.to_string())
        .map_err(|e| Error::Address(format!("{url}: {e}")))?
        .connect_timeout(Duration::from_secs(2))
        .tcp_nodelay(true);
    let https = url.starts_with("https://");
    match (https, ca_pem) {
        (true, Some(pem)) => {
            let tls = ClientTlsConfig::new().ca_certificate(Certificate::from_pem(pem));
            endpoint
                .tls_config(tls)
                .map_err(|e| Error::Address(format!("{url}: TLS settings: {e}")))
        }
        (true, None) => Err(Error::Address(format!(
            "{url} is https://: give --tls-ca FILE, the cluster's CA certificate \
             (ca.crt from `actaim cluster init`)"
        ))),
        (false, Some(_)) => Err(Error::Address(format!(
            "--tls-ca is given but {url} is not https://: use https:// for a coordinator \
             serving TLS"
        ))),
        (false, None) => Ok(endpoint),
    }
}

/// A lazily connecting client: the channel reconnects by itself, so a
/// coordinator that restarts is found again.
pub fn connect(url: &str, access: &Access) -> Result<Client> {
    let endpoint = endpoint(url, access.ca_pem.as_deref())?;
    let token = match &access.token {
        Some(t) => Some(format!("Bearer {t}").parse().map_err(|_| {
            Error::Address("the token holds characters not allowed in metadata".into())
        })?),
        None => None,
    };
    Ok(
        CoordinatorClient::with_interceptor(endpoint.connect_lazy(), Token(token))
            .max_decoding_message_size(actaim_proto::MAX_MESSAGE_BYTES),
    )
}

/// The TLS failure behind an error (a status or a transport error), if
/// any: a certificate that does not chain to the given CA, a name it does
/// not cover, or a peer that does not speak TLS. Waiting does not cure
/// these, so they are not retried.
pub fn tls_failure(e: &(dyn std::error::Error + 'static)) -> Option<String> {
    let mut at: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(e) = at {
        if let Some(t) = e.downcast_ref::<rustls::Error>() {
            return Some(t.to_string());
        }
        if let Some(t) = e
            .downcast_ref::<std::io::Error>()
            .and_then(|io| io.get_ref())
            .and_then(|inner| inner.downcast_ref::<rustls::Error>())
        {
            return Some(t.to_string());
        }
        at = e.source();
    }
    None
}

/// A failed call as this crate's error: a TLS failure said plainly, any
/// other status as it is.
pub fn call_error(s: Status) -> Error {
    match tls_failure(&s) {
        Some(why) => Error::Tls(format!(
            "{why} (is --tls-ca the cluster's CA, and does the coordinator serve TLS \
             under the URL's host name?)"
        )),
        None => Error::Rpc(s),
    }
}

/// Whether a status means "the coordinator is away, try again".
fn transient(s: &Status) -> bool {
    matches!(
        s.code(),
        Code::Unavailable
            | Code::ResourceExhausted
            | Code::Unknown
            | Code::DeadlineExceeded
            | Code::Cancelled
            | Code::Aborted
    )
}

/// Runs `call` until it succeeds or fails for a reason other than the
/// coordinator being away, backing off from 100 ms to 5 s, for at most
/// `patience`.
pub async fn with_retry<T, F, Fut>(what: &str, patience: Duration, mut call: F) -> Result<T>
where
    F: FnMut() -> Fut,
    Fut: Future<Output = std::result::Result<T, Status>>,
{
    let start = tokio::time::Instant::now();
    let mut delay = Duration::from_millis(100);
    loop {
        let s = match call().await {
            Ok(v) => return Ok(v),
            Err(s) => s,
        };
        if tls_failure(&s).is_some() || !transient(&s) || start.elapsed() >= patience {
            return Err(call_error(s));
        }
        tracing::warn!(what, code = ?s.code(), "coordinator away ({}); retrying in {:?}", s.message(), delay);
        crate::metrics::metrics().rpc_retried();
        tokio::time::sleep(delay).await;
        delay = (delay * 2).min(Duration::from_secs(5));
    }
}

/// The bytes of the coordinator's encoder bundle `version` (0: the latest),
/// streamed in chunks, retried while the coordinator is away.
pub async fn fetch_encoder_bytes(
    client: &Client,
    version: u32,
    patience: Duration,
) -> Result<Vec<u8>> {
    let bytes = with_retry("fetch encoder", patience, || {
        let mut c = client.clone();
        async move {
            let mut stream = c
                .fetch_encoder(actaim_proto::v1::FetchEncoderRequest { version })
                .await?
                .into_inner();
            let mut bytes = Vec::new();
            while let Some(chunk) = stream.message().await? {
                bytes.extend_from_slice(&chunk.data);
                if bytes.len() > actaim_proto::MAX_ENCODER_BYTES {
                    return Err(Status::out_of_range(format!(
                        "the coordinator's encoder is larger than {} bytes",
                        actaim_proto::MAX_ENCODER_BYTES
                    )));
                }
            }
            Ok(bytes)
        }
    })
    .await?;
    tracing::info!(version, bytes = bytes.len(), "encoder fetched");
    Ok(bytes)
}
