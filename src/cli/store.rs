//! Where shards are read from and written to: a folder, a store URL or a
//! coordinator's committed list; and how to reach an S3 store.

use std::sync::Arc;

use actaim_proto::v1 as pb;
use actaim_store::{S3Options, ShardEntry, ShardSet};
use anyhow::Context;
use clap::Args;

/// How to reach an S3-compatible store; credentials and anything not given
/// come from the standard AWS_* variables.
#[derive(Args, Debug, Clone, Default)]
pub struct S3Args {
    /// S3 endpoint, e.g. http://127.0.0.1:8333 (default: AWS_ENDPOINT_URL).
    #[arg(long)]
    s3_endpoint: Option<String>,
    /// Allow a plain-http S3 endpoint (default: AWS_ALLOW_HTTP).
    #[arg(long)]
    s3_allow_http: bool,
    /// S3 region (default: AWS_REGION, else us-east-1).
    #[arg(long)]
    s3_region: Option<String>,
}

impl S3Args {
    pub fn options(&self) -> S3Options {
        S3Options {
            endpoint: self.s3_endpoint.clone(),
            allow_http: self.s3_allow_http,
            region: self.s3_region.clone(),
            credentials: None,
        }
    }
}

/// Which shards a reader reads.
#[derive(Args, Debug, Clone)]
pub struct ShardsArgs {
    /// A folder of committed shards or a store URL (file:///abs/dir,
    /// s3://bucket/prefix): its committed shards.
    #[arg(long, required_unless_present = "coordinator")]
    shards: Option<String>,
    /// Read exactly the shards this coordinator committed (each checked
    /// against its recorded size and checksum), wherever they lie.
    #[arg(long, conflicts_with = "shards")]
    coordinator: Option<String>,
    #[command(flatten)]
    s3: S3Args,
}

impl ShardsArgs {
    /// The shards, listed. A coordinator needs the token (and its CA).
    #[cfg(feature = "torch")]
    pub fn set(&self, access: &super::access::AccessArgs) -> anyhow::Result<Arc<ShardSet>> {
        let s3 = self.s3.options();
        let set = match (&self.coordinator, &self.shards) {
            (Some(url), _) => {
                let entries = committed_list(url, &access.access()?)?;
                ShardSet::from_entries(entries, &format!("the shards committed at {url}"), &s3)
            }
            (None, Some(store)) => ShardSet::from_store(store, &s3)
                .with_context(|| format!("listing the shards of {store}"))?,
            (None, None) => anyhow::bail!("give --shards DIR|URL or --coordinator URL"),
        };
        tracing::info!(
            shards = set.entries().len(),
            source = set.source(),
            "shards listed"
        );
        Ok(Arc::new(set))
    }
}

/// A committed shard as readers take it.
pub fn entry_of(s: actaim_coordinator::records::ShardRecord) -> ShardEntry {
    ShardEntry {
        name: s.shard,
        url: s.location,
        bytes: Some(s.bytes),
        sha256: Some(s.sha256).filter(|x| !x.is_empty()),
    }
}

/// The shards an in-process coordinator committed (durable ones: the
/// caller's campaign has acknowledged them).
pub fn committed_in(shared: &actaim_coordinator::Shared, source: &str) -> Arc<ShardSet> {
    let entries = shared.lock().shards().into_iter().map(entry_of).collect();
    Arc::new(ShardSet::from_entries(
        entries,
        source,
        &S3Options::default(),
    ))
}

/// The shards a coordinator committed, in its order.
pub fn committed_list(
    url: &str,
    access: &actaim_worker::client::Access,
) -> anyhow::Result<Vec<ShardEntry>> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let shards = rt.block_on(async {
        let mut client = actaim_worker::client::connect(url, access)?;
        let r = client
            .list_shards(pb::ListShardsRequest {})
            .await
            .map_err(actaim_worker::client::call_error)
            .with_context(|| format!("listing the committed shards at {url}"))?;
        anyhow::Ok(r.into_inner().shards)
    })?;
    Ok(shards
        .into_iter()
        .map(|s| ShardEntry {
            name: s.shard,
            url: s.location,
            bytes: Some(s.bytes),
            sha256: Some(s.sha256).filter(|x| !x.is_empty()),
        })
        .collect())
}
