//! [`ShardSet`]: the shards a reader reads, from a store's committed
//! objects or from a coordinator's list, opened one by one from any
//! thread (blocking), each checked against its recorded size and checksum.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

use actaim_shards::ShardReader;

use crate::error::{Error, Result};
use crate::location::{Location, S3Options, split_object_url};
use crate::store::{PENDING, ShardStore, is_shard_name, sha256_hex};

/// One shard to read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShardEntry {
    /// Its name (unique in the set).
    pub name: String,
    /// Its URL (`file:///…`, `s3://…`, or a plain path).
    pub url: String,
    /// Its size, when a coordinator recorded it.
    pub bytes: Option<u64>,
    /// Its SHA-256 (hex), when a coordinator recorded it.
    pub sha256: Option<String>,
}

/// The shards to read and the means to fetch them.
pub struct ShardSet {
    entries: Vec<ShardEntry>,
    source: String,
    s3: S3Options,
    stores: Mutex<HashMap<String, Arc<ShardStore>>>,
    runtime: OnceLock<std::result::Result<tokio::runtime::Runtime, String>>,
}

impl std::fmt::Debug for ShardSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShardSet")
            .field("source", &self.source)
            .field("entries", &self.entries.len())
            .finish_non_exhaustive()
    }
}

impl ShardSet {
    /// The committed shards of the store at `url` (a folder, `file://` or
    /// `s3://`): the `*.mcap` objects at its root, never `pending/` nor
    /// `.tmp` files.
    ///
    /// # Errors
    /// A bad URL, or the store cannot be listed.
    pub fn from_store(url: &str, s3: &S3Options) -> Result<Self> {
        let mut set = Self::new(Vec::new(), url.to_owned(), s3);
        set.entries = match Location::parse(url)? {
            // A plain read of the folder: no I/O threads for local data.
            Location::Folder(dir) => list_folder(&dir)?,
            Location::S3 { .. } => {
                let store = set.store(url)?;
                set.block_on(async { store.list().await })??
                    .committed
                    .into_iter()
                    .map(|o| ShardEntry {
                        name: o.name,
                        url: o.url,
                        bytes: None,
                        sha256: None,
                    })
                    .collect()
            }
        };
        Ok(set)
    }

    /// The given shards (e.g. a coordinator's committed list), described
    /// as `source` in messages.
    #[must_use]
    pub fn from_entries(entries: Vec<ShardEntry>, source: &str, s3: &S3Options) -> Self {
        Self::new(entries, source.to_owned(), s3)
    }

    fn new(entries: Vec<ShardEntry>, source: String, s3: &S3Options) -> Self {
        Self {
            entries,
            source,
            s3: s3.clone(),
            stores: Mutex::new(HashMap::new()),
            runtime: OnceLock::new(),
        }
    }

    /// The shards, in the order listed.
    #[must_use]
    pub fn entries(&self) -> &[ShardEntry] {
        &self.entries
    }

    /// Where the list came from, for messages.
    #[must_use]
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Opens one shard: a local file is memory-mapped, a remote object
    /// fetched whole; either is checked against the recorded size and
    /// checksum. Blocking: call it from plain threads (decoding threads),
    /// not from inside an async runtime.
    ///
    /// # Errors
    /// [`Error::Mismatch`] naming the shard when its size or checksum is
    /// not what was committed; fetch and format errors otherwise.
    pub fn open(&self, entry: &ShardEntry) -> Result<ShardReader> {
        let reader = match Location::parse(&entry.url) {
            Ok(Location::Folder(path)) => {
                // Committed but not promoted yet (see `store`): still pending.
                let pending = match (path.parent(), path.file_name()) {
                    (Some(dir), Some(name)) if !path.exists() => dir.join(PENDING).join(name),
                    _ => path,
                };
                ShardReader::open(pending)?
            }
            Ok(Location::S3 { .. }) => {
                let (root, name) = split_object_url(&entry.url)?;
                let store = self.store(&root)?;
                let data = self.block_on(async { store.get(&name).await })??;
                check_size(entry, data.len() as u64)?;
                check_sum(entry, &data)?;
                return Ok(ShardReader::from_bytes(entry.url.clone(), data)?);
            }
            Err(e) => return Err(e),
        };
        check_size(entry, reader.bytes())?;
        check_sum(entry, reader.raw())?;
        Ok(reader)
    }

    fn store(&self, root: &str) -> Result<Arc<ShardStore>> {
        let mut stores = self
            .stores
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(s) = stores.get(root) {
            return Ok(Arc::clone(s));
        }
        // The S3 client's connections belong to the runtime that made them.
        let store = self.block_on(async { ShardStore::open(root, &self.s3) })??;
        let store = Arc::new(store);
        stores.insert(root.to_owned(), Arc::clone(&store));
        Ok(store)
    }

    fn block_on<F: std::future::Future>(&self, f: F) -> Result<F::Output> {
        let rt = self.runtime.get_or_init(|| {
            tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .thread_name("actaim-store")
                .enable_all()
                .build()
                .map_err(|e| e.to_string())
        });
        match rt {
            Ok(rt) => Ok(rt.block_on(f)),
            Err(e) => Err(Error::Runtime(std::io::Error::other(e.clone()))),
        }
    }
}

fn list_folder(dir: &std::path::Path) -> Result<Vec<ShardEntry>> {
    let mut entries = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let e = e.map_err(|e| Error::io(dir, e))?;
        let name = e.file_name().to_string_lossy().into_owned();
        let is_file = e.file_type().map_err(|x| Error::io(e.path(), x))?.is_file();
        if is_file && is_shard_name(&name) {
            let path: PathBuf = e.path();
            entries.push(ShardEntry {
                name,
                url: path.display().to_string(),
                bytes: None,
                sha256: None,
            });
        }
    }
    entries.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(entries)
}

fn check_size(entry: &ShardEntry, got: u64) -> Result<()> {
    match entry.bytes {
        Some(want) if want != got => Err(Error::Mismatch {
            shard: entry.url.clone(),
            reason: format!("{got} bytes, but {want} were committed (cut short or replaced)"),
        }),
        _ => Ok(()),
    }
}

fn check_sum(entry: &ShardEntry, data: &[u8]) -> Result<()> {
    match &entry.sha256 {
        Some(want) if !want.is_empty() => {
            let got = sha256_hex(data);
            if &got == want {
                Ok(())
            } else {
                Err(Error::Mismatch {
                    shard: entry.url.clone(),
                    reason: format!("checksum sha256 {got}, but {want} was committed"),
                })
            }
        }
        _ => Ok(()),
    }
}
