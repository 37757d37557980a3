//! The worker's side of the shard store: where shards are written first
//! (the spool), uploading with retries, promoting after the commit, and
//! reconciling what a predecessor of the same name left behind.
//!
//! The order that keeps readers exact: write and fsync locally, upload to
//! the store's `pending/`, check the stored size, commit (size, checksum,
//! URL) with the coordinator, and only once the commit is acknowledged
//! promote the object to the store's root, which is all readers of the
//! store see. A worker killed anywhere in between leaves at most a pending
//! object; its successor asks the coordinator what was committed, then
//! promotes that and deletes the rest.

use std::collections::HashSet;
use std::future::Future;
use std::path::{Path, PathBuf};
use std::time::Duration;

use actaim_proto::v1 as pb;
use actaim_store::{ShardStore, Uploaded};

use crate::client::{Client, with_retry};
use crate::error::Result;

/// Where this worker writes shard files before they are uploaded: in a
/// folder store, its `pending/` folder itself (the upload is the write);
/// for S3, `spool` or a folder per worker name under the system's
/// temporary folder.
pub fn spool_dir(store: &ShardStore, spool: Option<&Path>, name: &str) -> PathBuf {
    if let Some(dir) = store.local_pending_dir() {
        return dir;
    }
    spool.map_or_else(
        || {
            let safe: String = name
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '-' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            std::env::temp_dir().join("actaim-spool").join(safe)
        },
        Path::to_path_buf,
    )
}

/// Retries `op` with backoff from 200 ms to 5 s for at most `patience`.
async fn retrying<T, F, Fut>(what: &str, patience: Duration, mut op: F) -> Result<T>
where
    F: FnMut() -> Fut,
    Fut: Future<Output = actaim_store::Result<T>>,
{
    let start = tokio::time::Instant::now();
    let mut delay = Duration::from_millis(200);
    loop {
        match op().await {
            Ok(v) => return Ok(v),
            Err(e) if start.elapsed() < patience => {
                tracing::warn!(what, "shard store failed ({e}); retrying in {delay:?}");
                crate::metrics::metrics().store_retried();
                tokio::time::sleep(delay).await;
                delay = (delay * 2).min(Duration::from_secs(5));
            }
            Err(e) => return Err(e.into()),
        }
    }
}

/// Uploads a written shard to `pending/`, retrying while the store is away.
pub async fn upload(
    store: &ShardStore,
    file: &Path,
    name: &str,
    patience: Duration,
) -> Result<Uploaded> {
    retrying("upload", patience, || store.upload(file, name)).await
}

/// Promotes a committed shard, retrying while the store is away. A failure
/// after that is only logged: the shard counts and readers of the
/// coordinator's list find it in `pending/`; this worker's successor or
/// `actaim shards gc --delete` promotes it.
pub async fn promote(store: &ShardStore, name: &str, patience: Duration) {
    if let Err(e) = retrying("promote", patience, || store.promote(name)).await {
        tracing::error!(shard = name, "committed but not promoted: {e}");
    }
}

/// Deletes what a refused or abandoned batch left: its pending objects and
/// its local files. Failures are logged (an orphan is never read; `shards
/// gc` finds it).
pub async fn discard(store: &ShardStore, names: &[String], files: &[PathBuf]) {
    for n in names {
        if let Err(e) = store.delete_pending(n).await {
            tracing::warn!(shard = %n, "could not delete an uncommitted upload: {e}");
        }
    }
    for f in files {
        let _ = std::fs::remove_file(f);
    }
}

/// What reconciliation did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Reconciled {
    /// Committed shards moved out of `pending/`.
    pub promoted: u64,
    /// Uploads (and unfinished files) that were never committed, deleted.
    pub deleted: u64,
}

/// Settles what the workers this one replaced left in the store: each of
/// their pending objects is promoted if the coordinator committed it and
/// deleted otherwise. Safe because the coordinator retired them when this
/// worker registered: nothing they sent later can count.
pub async fn reconcile(
    client: &Client,
    store: &ShardStore,
    predecessors: &[String],
    spool: &Path,
    patience: Duration,
) -> Result<Reconciled> {
    let mut done = Reconciled::default();
    if predecessors.is_empty() {
        return Ok(done);
    }
    let theirs = |name: &str| {
        predecessors.iter().any(|p| {
            name.strip_prefix(p.as_str())
                .is_some_and(|r| r.starts_with('-'))
        })
    };
    let listing = retrying("list the store", patience, || store.list()).await?;
    let committed: HashSet<String> = with_retry("list shards", patience, || {
        let mut c = client.clone();
        async move {
            c.list_shards(pb::ListShardsRequest {})
                .await
                .map(tonic::Response::into_inner)
        }
    })
    .await?
    .shards
    .into_iter()
    .filter(|s| predecessors.contains(&s.worker_id))
    .map(|s| s.shard)
    .collect();
    for object in listing.pending.iter().filter(|o| theirs(&o.name)) {
        if committed.contains(&object.name) {
            retrying("promote", patience, || store.promote(&object.name)).await?;
            done.promoted += 1;
        } else {
            retrying("delete", patience, || store.delete_pending(&object.name)).await?;
            done.deleted += 1;
        }
    }
    // A separate spool (S3) holds only files of this name's workers.
    if store.local_pending_dir().as_deref() != Some(spool)
        && let Ok(entries) = std::fs::read_dir(spool)
    {
        for e in entries.flatten() {
            let _ = std::fs::remove_file(e.path());
        }
    }
    if done != Reconciled::default() {
        tracing::info!(
            predecessors = ?predecessors,
            promoted = done.promoted,
            deleted = done.deleted,
            "reconciled what earlier workers of this name left in the store"
        );
    }
    Ok(done)
}

/// Test hook: `ACTAIM_WORKER_FAILPOINT=<point>` makes the worker die at
/// that point of its first batch as a SIGKILL would (no unwinding, no
/// cleanup). Points: `after-upload` (uploaded, not committed) and
/// `after-commit` (committed, not promoted).
pub fn failpoint(point: &str) {
    if std::env::var("ACTAIM_WORKER_FAILPOINT").is_ok_and(|p| p == point) {
        tracing::warn!(point, "failpoint reached: aborting");
        std::process::abort();
    }
}
