//! [`ShardStore`]: one store of shards (a folder or an S3 prefix) and the
//! commit layout inside it.
//!
//! ```text
//! <root>/<name>.mcap           committed: the coordinator acknowledged it
//! <root>/pending/<name>.mcap   uploaded, not (yet) known to be committed
//! <root>/pending/<name>.mcap.tmp   being written (folder stores only)
//! ```
//!
//! A worker uploads to `pending/`, commits with the coordinator, and only
//! then promotes the object to the root. Readers of a store list the root
//! only, so an object that was never acknowledged is never read. A shard
//! whose commit was acknowledged but whose worker died before promoting it
//! is promoted by that worker's successor (same name) or by `actaim shards
//! gc --delete`; readers that take the coordinator's list read it from
//! `pending/` meanwhile.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use bytes::Bytes;
use futures::TryStreamExt;
use object_store::aws::AmazonS3Builder;
use object_store::local::LocalFileSystem;
use object_store::path::Path as Key;
use object_store::{
    BackoffConfig, ClientOptions, ObjectStore, ObjectStoreExt, PutPayload, RetryConfig,
    WriteMultipart,
};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::location::{Location, S3Options};

/// The folder of uploaded, uncommitted objects inside a store.
pub const PENDING: &str = "pending";

/// Objects at least this large are uploaded in parts.
const MULTIPART_BYTES: usize = 16 << 20;
/// The part size of multipart uploads (S3's minimum is 5 MiB).
const PART_BYTES: usize = 8 << 20;

/// An object in a store.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct StoredObject {
    /// Its name (the last segment of its key).
    pub name: String,
    /// Its URL.
    pub url: String,
    /// Its size.
    pub bytes: u64,
    /// Seconds since it was last written.
    pub age_s: u64,
}

/// What a store holds.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Listing {
    /// Committed shards (`*.mcap` at the root), sorted by name.
    pub committed: Vec<StoredObject>,
    /// Everything under `pending/`, sorted by name.
    pub pending: Vec<StoredObject>,
}

/// A shard uploaded to `pending/`: what the worker commits.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Uploaded {
    /// The shard's name.
    pub name: String,
    /// Where it will lie once promoted (what the coordinator records).
    pub url: String,
    /// Its size, checked against the stored object.
    pub bytes: u64,
    /// SHA-256 of its bytes, lowercase hex.
    pub sha256: String,
}

/// A store of shards.
#[derive(Clone, Debug)]
pub struct ShardStore {
    location: Location,
    url: String,
    /// The URL and, for S3, the endpoint: what errors name.
    display: String,
    inner: Arc<dyn ObjectStore>,
    prefix: Key,
}

impl ShardStore {
    /// Opens the store at `url` (see [`Location::parse`]). A folder is
    /// created if missing. Nothing is sent over the network: use
    /// [`ShardStore::check`] to find out whether the store works.
    ///
    /// # Errors
    /// A bad URL, a folder that cannot be created, or S3 settings the
    /// client refuses.
    pub fn open(url: &str, s3: &S3Options) -> Result<Self> {
        let location = Location::parse(url)?;
        let canonical = location.url();
        let (inner, display, prefix): (Arc<dyn ObjectStore>, String, Key) = match &location {
            Location::Folder(dir) => {
                std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
                let fs = LocalFileSystem::new_with_prefix(dir)
                    .map_err(|source| Error::Store {
                        store: canonical.clone(),
                        what: "opening the folder".into(),
                        source,
                    })?
                    // The writer fsyncs each shard before its upload; the
                    // promotion's rename need not be durable: one lost in a
                    // crash leaves the shard in pending/, where readers of
                    // the coordinator's list find it and a successor or gc
                    // promotes it again. (Two directory fsyncs per batch
                    // cost a third of a worker's rate here.)
                    .with_fsync(false);
                (Arc::new(fs), canonical.clone(), Key::default())
            }
            Location::S3 { bucket, prefix } => {
                let endpoint = s3.effective_endpoint();
                let display = format!("{canonical} (bucket {bucket} at {endpoint})");
                let mut b = AmazonS3Builder::from_env()
                    .with_bucket_name(bucket)
                    .with_retry(RetryConfig {
                        backoff: BackoffConfig {
                            init_backoff: Duration::from_millis(100),
                            max_backoff: Duration::from_secs(2),
                            base: 2.0,
                        },
                        // The worker retries uploads itself, with the lease
                        // kept alive; a store's own retries stay short.
                        max_retries: 2,
                        retry_timeout: Duration::from_secs(10),
                    })
                    .with_client_options(
                        ClientOptions::new()
                            .with_connect_timeout(Duration::from_secs(3))
                            .with_timeout(Duration::from_secs(60))
                            .with_allow_http(s3.allow_http || env_allows_http()),
                    );
                if let Some(e) = &s3.endpoint {
                    b = b.with_endpoint(e);
                }
                if s3.allow_http {
                    b = b.with_allow_http(true);
                }
                if let Some(r) = &s3.region {
                    b = b.with_region(r);
                }
                if let Some((id, secret)) = &s3.credentials {
                    b = b.with_access_key_id(id).with_secret_access_key(secret);
                }
                let store = b.build().map_err(|source| Error::Store {
                    store: display.clone(),
                    what: "configuring the S3 client".into(),
                    source,
                })?;
                (Arc::new(store), display, Key::from(prefix.as_str()))
            }
        };
        Ok(Self {
            location,
            url: canonical,
            display,
            inner,
            prefix,
        })
    }

    /// The store's canonical URL.
    #[must_use]
    pub fn url(&self) -> &str {
        &self.url
    }

    /// The store's URL and, for S3, bucket and endpoint.
    #[must_use]
    pub fn describe(&self) -> &str {
        &self.display
    }

    /// The folder of a folder store.
    #[must_use]
    pub fn folder(&self) -> Option<&Path> {
        match &self.location {
            Location::Folder(p) => Some(p),
            Location::S3 { .. } => None,
        }
    }

    /// Where a folder store's writers put their files: its `pending/`
    /// folder, so that the upload is the write itself.
    #[must_use]
    pub fn local_pending_dir(&self) -> Option<PathBuf> {
        self.folder().map(|p| p.join(PENDING))
    }

    /// The URL of the committed object `name`.
    #[must_use]
    pub fn object_url(&self, name: &str) -> String {
        format!("{}/{name}", self.url)
    }

    fn key(&self, name: &str) -> Key {
        self.prefix.clone().join(name)
    }

    fn pending_key(&self, name: &str) -> Key {
        self.prefix.clone().join(PENDING).join(name)
    }

    fn err(&self, what: String) -> impl FnOnce(object_store::Error) -> Error + '_ {
        move |source| Error::Store {
            store: self.display.clone(),
            what,
            source,
        }
    }

    /// Checks that the store answers and (with `write`) takes writes: a
    /// listing, then a probe object written and deleted. Call it before
    /// leasing any work.
    ///
    /// # Errors
    /// [`Error::Unusable`] naming the store, its bucket and endpoint, with
    /// a diagnosis: missing bucket, refused credentials, unreachable
    /// endpoint.
    pub async fn check(&self, write: bool) -> Result<()> {
        let unusable = |e: object_store::Error| Error::Unusable {
            store: self.display.clone(),
            reason: diagnose(&e),
        };
        self.inner
            .list_with_delimiter(Some(&self.prefix))
            .await
            .map_err(unusable)?;
        if write {
            let nonce = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos());
            let probe = self.pending_key(&format!(".probe-{}-{nonce}", std::process::id()));
            self.inner
                .put(&probe, PutPayload::from_static(b"actaim"))
                .await
                .map_err(unusable)?;
            self.inner.delete(&probe).await.map_err(unusable)?;
        }
        Ok(())
    }

    /// Uploads the local shard file `file` to `pending/<name>`, then checks
    /// the stored size. In a folder store whose writer wrote `file` in
    /// place (see [`ShardStore::local_pending_dir`]) nothing is copied.
    ///
    /// # Errors
    /// Reading the file, the upload, or a stored size that differs.
    pub async fn upload(&self, file: &Path, name: &str) -> Result<Uploaded> {
        check_name(name)?;
        let path = file.to_owned();
        let data = tokio::task::spawn_blocking(move || std::fs::read(&path).map(Bytes::from))
            .await
            .map_err(|e| Error::io(file, std::io::Error::other(e)))?
            .map_err(|e| Error::io(file, e))?;
        let sha256 = sha256_hex(&data);
        let bytes = data.len() as u64;
        let key = self.pending_key(name);
        let in_place = self
            .local_pending_dir()
            .is_some_and(|d| d.join(name) == file);
        if !in_place {
            self.put(&key, data).await?;
        }
        let head = self
            .inner
            .head(&key)
            .await
            .map_err(self.err(format!("checking the upload of {name}")))?;
        if head.size != bytes {
            return Err(Error::Mismatch {
                shard: self.object_url(name),
                reason: format!("uploaded {} bytes but {bytes} were sent", head.size),
            });
        }
        Ok(Uploaded {
            name: name.to_owned(),
            url: self.object_url(name),
            bytes,
            sha256,
        })
    }

    async fn put(&self, key: &Key, data: Bytes) -> Result<()> {
        let what = || format!("uploading {key}");
        if data.len() < MULTIPART_BYTES {
            self.inner
                .put(key, PutPayload::from(data))
                .await
                .map_err(self.err(what()))?;
            return Ok(());
        }
        let upload = self
            .inner
            .put_multipart(key)
            .await
            .map_err(self.err(what()))?;
        let mut w = WriteMultipart::new_with_chunk_size(upload, PART_BYTES);
        w.put(data);
        w.finish().await.map_err(self.err(what()))?;
        Ok(())
    }

    /// Moves `pending/<name>` to the root: the shard is committed. Done
    /// already (the object is at the root and not pending) counts as done.
    ///
    /// # Errors
    /// The object is in neither place, or the store fails.
    pub async fn promote(&self, name: &str) -> Result<()> {
        check_name(name)?;
        let (from, to) = (self.pending_key(name), self.key(name));
        match self.inner.rename(&from, &to).await {
            Ok(()) => Ok(()),
            Err(object_store::Error::NotFound { .. }) if self.inner.head(&to).await.is_ok() => {
                Ok(())
            }
            Err(e) => Err(self.err(format!("promoting {name}"))(e)),
        }
    }

    /// Deletes `pending/<name>` (an object that was never committed).
    ///
    /// # Errors
    /// The store fails (a missing object is not an error).
    pub async fn delete_pending(&self, name: &str) -> Result<()> {
        match self.inner.delete(&self.pending_key(name)).await {
            Ok(()) | Err(object_store::Error::NotFound { .. }) => Ok(()),
            Err(e) => Err(self.err(format!("deleting pending {name}"))(e)),
        }
    }

    /// Deletes the committed object `name` (only `shards gc` does: an
    /// object at the root that no committed shard names).
    ///
    /// # Errors
    /// The store fails (a missing object is not an error).
    pub async fn delete_committed(&self, name: &str) -> Result<()> {
        match self.inner.delete(&self.key(name)).await {
            Ok(()) | Err(object_store::Error::NotFound { .. }) => Ok(()),
            Err(e) => Err(self.err(format!("deleting {name}"))(e)),
        }
    }

    /// What the store holds: the committed shards at its root and
    /// everything under `pending/`.
    ///
    /// # Errors
    /// The store fails.
    pub async fn list(&self) -> Result<Listing> {
        let now = chrono_now();
        let object = |m: object_store::ObjectMeta, url: String| StoredObject {
            name: m.location.filename().unwrap_or_default().to_owned(),
            url,
            bytes: m.size,
            age_s: u64::try_from((now - m.last_modified.timestamp()).max(0)).unwrap_or(0),
        };
        let root = self
            .inner
            .list_with_delimiter(Some(&self.prefix))
            .await
            .map_err(self.err("listing".into()))?;
        let mut listing = Listing::default();
        for m in root.objects {
            let name = m.location.filename().unwrap_or_default().to_owned();
            if is_shard_name(&name) {
                let url = self.object_url(&name);
                listing.committed.push(object(m, url));
            }
        }
        let pending: Vec<object_store::ObjectMeta> = self
            .inner
            .list(Some(&self.prefix.clone().join(PENDING)))
            .try_collect()
            .await
            .map_err(self.err("listing pending/".into()))?;
        for m in pending {
            let name = m.location.filename().unwrap_or_default().to_owned();
            let url = format!("{}/{PENDING}/{name}", self.url);
            listing.pending.push(object(m, url));
        }
        listing.committed.sort_by(|a, b| a.name.cmp(&b.name));
        listing.pending.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(listing)
    }

    /// The bytes of shard `name`: the committed object, or the pending one
    /// if it has not been promoted yet.
    ///
    /// # Errors
    /// Neither exists, or the store fails.
    pub async fn get(&self, name: &str) -> Result<Bytes> {
        check_name(name)?;
        let what = || format!("reading {name}");
        match self.inner.get(&self.key(name)).await {
            Ok(r) => r.bytes().await.map_err(self.err(what())),
            Err(object_store::Error::NotFound { .. }) => {
                let r = self
                    .inner
                    .get(&self.pending_key(name))
                    .await
                    .map_err(self.err(what()))?;
                r.bytes().await.map_err(self.err(what()))
            }
            Err(e) => Err(self.err(what())(e)),
        }
    }
}

fn env_allows_http() -> bool {
    std::env::var("AWS_ALLOW_HTTP").is_ok_and(|v| v == "true" || v == "1")
}

fn chrono_now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_secs()).unwrap_or(i64::MAX))
}

/// Whether `name` is a committed shard's file name.
#[must_use]
pub fn is_shard_name(name: &str) -> bool {
    name.ends_with(".mcap") && !name.starts_with('.')
}

fn check_name(name: &str) -> Result<()> {
    if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
        return Err(Error::BadUrl {
            url: name.to_owned(),
            reason: "a shard's name is one plain file name".to_owned(),
        });
    }
    Ok(())
}

/// SHA-256 of `data`, lowercase hex.
#[must_use]
pub fn sha256_hex(data: &[u8]) -> String {
    let digest = Sha256::digest(data);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// A human diagnosis of why a store cannot be used, with its own message.
fn diagnose(e: &object_store::Error) -> String {
    let mut text = e.to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    let unreachable = [
        "Connection refused",
        "tcp connect error",
        "dns error",
        "timed out",
    ]
    .iter()
    .any(|k| text.contains(k));
    let refused = [
        "InvalidAccessKeyId",
        "SignatureDoesNotMatch",
        "AccessDenied",
        "Forbidden",
    ]
    .iter()
    .any(|k| text.contains(k));
    let what = if text.contains("NoSuchBucket") || text.contains("bucket does not exist") {
        "the bucket does not exist"
    } else if unreachable {
        "the endpoint cannot be reached (--s3-endpoint / AWS_ENDPOINT_URL)"
    } else if refused {
        "the credentials were refused (AWS_ACCESS_KEY_ID / AWS_SECRET_ACCESS_KEY)"
    } else {
        "the store refused the request"
    };
    format!("{what}: {text}")
}
