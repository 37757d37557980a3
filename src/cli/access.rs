//! How a coordinator and its clients trust each other: the shared token
//! (from a file or the `ACTAIM_TOKEN` environment variable; off only when
//! asked for explicitly) and TLS (the coordinator's certificate and key;
//! the cluster's CA for clients). `actaim cluster init` makes all three.

use std::path::{Path, PathBuf};

use actaim_worker::client::Access;

use anyhow::{Context, bail};
use clap::Args;

/// Token arguments.
#[derive(Args, Debug, Clone)]
pub struct TokenArgs {
    /// File holding the shared token (default: the ACTAIM_TOKEN variable).
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// Run without a token (local runs only: anyone who reaches the port
    /// can lease and report).
    #[arg(long)]
    insecure_no_auth: bool,
}

impl TokenArgs {
    /// The token, or None when explicitly disabled.
    pub fn token(&self) -> anyhow::Result<Option<String>> {
        if self.insecure_no_auth {
            return Ok(None);
        }
        if let Some(path) = &self.token_file {
            let t = std::fs::read_to_string(path)
                .with_context(|| format!("reading token file {}", path.display()))?;
            let t = t.trim().to_string();
            if t.is_empty() {
                bail!("token file {} is empty", path.display());
            }
            return Ok(Some(t));
        }
        match std::env::var("ACTAIM_TOKEN") {
            Ok(t) if !t.trim().is_empty() => Ok(Some(t.trim().to_string())),
            _ => bail!(
                "no token: set ACTAIM_TOKEN or --token-file (or --insecure-no-auth for a local run)"
            ),
        }
    }
}

/// What a client of the coordinator gives: the token and, for an
/// `https://` coordinator, the CA its certificate must chain to.
#[derive(Args, Debug, Clone)]
pub struct AccessArgs {
    #[command(flatten)]
    token: TokenArgs,
    /// The cluster CA's certificate (PEM), for an https:// coordinator
    /// (ca.crt from `actaim cluster init`).
    #[arg(long)]
    tls_ca: Option<PathBuf>,
}

impl AccessArgs {
    /// The token and the CA, read.
    pub fn access(&self) -> anyhow::Result<Access> {
        Ok(Access {
            token: self.token.token()?,
            ca_pem: self.tls_ca.as_deref().map(read_pem).transpose()?,
        })
    }
}

/// The coordinator's TLS: its certificate chain and key, both or neither.
#[derive(Args, Debug, Clone)]
pub struct ServerTlsArgs {
    /// The coordinator's certificate chain (PEM): serve gRPC over TLS.
    /// Without it the coordinator serves plaintext (loopback only).
    #[arg(long, requires = "tls_key")]
    tls_cert: Option<PathBuf>,
    /// The private key (PEM) of --tls-cert.
    #[arg(long, requires = "tls_cert")]
    tls_key: Option<PathBuf>,
}

impl ServerTlsArgs {
    /// The identity to serve with, or None for plaintext.
    pub fn identity(&self) -> anyhow::Result<Option<tonic::transport::Identity>> {
        let (Some(cert), Some(key)) = (&self.tls_cert, &self.tls_key) else {
            return Ok(None);
        };
        let identity = tonic::transport::Identity::from_pem(read_pem(cert)?, read_pem(key)?);
        // Checked now (parse, key against certificate), before the port is
        // announced, rather than when the server starts.
        tonic::transport::Server::builder()
            .tls_config(tonic::transport::ServerTlsConfig::new().identity(identity.clone()))
            .with_context(|| {
                format!(
                    "--tls-cert {} with --tls-key {}",
                    cert.display(),
                    key.display()
                )
            })?;
        Ok(Some(identity))
    }
}

/// A PEM file's bytes, refused early when it holds no PEM block (rustls'
/// own error comes only at the first handshake, far from the flag).
fn read_pem(path: &Path) -> anyhow::Result<Vec<u8>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if !bytes.windows(11).any(|w| w == b"-----BEGIN ") {
        bail!("{} is not PEM (no '-----BEGIN ' line)", path.display());
    }
    Ok(bytes)
}
