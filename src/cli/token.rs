//! The shared token of a coordinator and its workers: from a file or the
//! `ACTAIM_TOKEN` environment variable; off only when asked for explicitly.

use std::path::PathBuf;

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
