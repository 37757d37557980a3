//! The durable store: redb tables of JSON records, written by one writer
//! thread with group commit.
//!
//! The campaign changes its in-memory state under its lock and hands the
//! matching [`Changes`] to [`Store::submit`], which only queues them. The
//! writer thread drains the queue, merges what it found into one redb
//! transaction and commits it, durably (fsync) if any of them asked for it.
//! So no fsync happens under the campaign's lock, and many shard commits
//! that arrive together share one fsync.
//!
//! Order is kept: changes are written in the order they were submitted, and
//! a durable commit persists every earlier one too. A crash can therefore
//! lose only a suffix of the non-durable changes (hand-outs of new rounds,
//! observations), never a durable one that was acknowledged: callers of a
//! durable change wait on its [`Durable`] receipt before they answer.
//!
//! What is not stored at all: leases and reported-but-uncommitted results.
//! After a restart every action that was not counted is pending again and
//! late reports of the old leases are refused, so nothing counts twice.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use redb::{Database, Durability, ReadableDatabase, ReadableTable, TableDefinition};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{Error, Result};

const META: TableDefinition<&str, &[u8]> = TableDefinition::new("meta");
const TASKS: TableDefinition<u64, &[u8]> = TableDefinition::new("tasks");
const OBSERVATIONS: TableDefinition<u64, &[u8]> = TableDefinition::new("observations");
const ACTIONS: TableDefinition<u64, &[u8]> = TableDefinition::new("actions");
const SHARDS: TableDefinition<&str, &[u8]> = TableDefinition::new("shards");
const WORKERS: TableDefinition<&str, &[u8]> = TableDefinition::new("workers");
const ENCODERS: TableDefinition<u32, &[u8]> = TableDefinition::new("encoders");

/// One batch of writes; a later write of the same key replaces an earlier.
#[derive(Default)]
pub struct Changes {
    meta: BTreeMap<String, Vec<u8>>,
    tasks: BTreeMap<u64, Vec<u8>>,
    observations: BTreeMap<u64, Vec<u8>>,
    actions: BTreeMap<u64, Vec<u8>>,
    shards: BTreeMap<String, Vec<u8>>,
    workers: BTreeMap<String, Vec<u8>>,
    /// Workers whose records are deleted (after the writes above).
    removed_workers: std::collections::BTreeSet<String>,
    encoders: BTreeMap<u32, Vec<u8>>,
    /// Whether the commit must be on disk before its receipt resolves.
    pub durable: bool,
}

impl Changes {
    /// Changes that must be on disk before their receipt resolves.
    pub fn durable() -> Self {
        Self {
            durable: true,
            ..Self::default()
        }
    }

    /// Whether there is nothing to write.
    pub fn is_empty(&self) -> bool {
        self.meta.is_empty()
            && self.tasks.is_empty()
            && self.observations.is_empty()
            && self.actions.is_empty()
            && self.shards.is_empty()
            && self.workers.is_empty()
            && self.removed_workers.is_empty()
            && self.encoders.is_empty()
    }

    pub fn meta(&mut self, key: &str, v: &impl Serialize) -> Result<()> {
        self.meta.insert(key.into(), serde_json::to_vec(v)?);
        Ok(())
    }
    pub fn task(&mut self, id: usize, v: &impl Serialize) -> Result<()> {
        self.tasks.insert(id as u64, serde_json::to_vec(v)?);
        Ok(())
    }
    pub fn observation(&mut self, task: usize, v: &impl Serialize) -> Result<()> {
        self.observations
            .insert(task as u64, serde_json::to_vec(v)?);
        Ok(())
    }
    pub fn action(&mut self, id: u64, v: &impl Serialize) -> Result<()> {
        self.actions.insert(id, serde_json::to_vec(v)?);
        Ok(())
    }
    pub fn shard(&mut self, key: &str, v: &impl Serialize) -> Result<()> {
        self.shards.insert(key.into(), serde_json::to_vec(v)?);
        Ok(())
    }
    pub fn worker(&mut self, id: &str, v: &impl Serialize) -> Result<()> {
        self.workers.insert(id.into(), serde_json::to_vec(v)?);
        Ok(())
    }
    pub fn remove_worker(&mut self, id: &str) {
        self.removed_workers.insert(id.into());
    }
    pub fn encoder(&mut self, version: u32, bytes: Vec<u8>) {
        self.encoders.insert(version, bytes);
    }

    fn merge(&mut self, other: Changes) {
        self.meta.extend(other.meta);
        self.tasks.extend(other.tasks);
        self.observations.extend(other.observations);
        self.actions.extend(other.actions);
        self.shards.extend(other.shards);
        self.workers.extend(other.workers);
        self.removed_workers.extend(other.removed_workers);
        self.encoders.extend(other.encoders);
        self.durable |= other.durable;
    }
}

/// Resolves once a durable change is on disk (or its write failed).
#[must_use = "a durable change is only safe to acknowledge after waiting on it"]
pub struct Durable(mpsc::Receiver<std::result::Result<(), String>>);

impl Durable {
    /// Blocks until the change is on disk.
    pub fn wait(self) -> Result<()> {
        match self.0.recv() {
            Ok(r) => r.map_err(Error::Store),
            Err(_) => Err(Error::Store("the store's writer stopped".into())),
        }
    }

    /// Waits without blocking an async runtime's thread.
    pub async fn wait_async(self) -> Result<()> {
        tokio::task::spawn_blocking(move || self.wait())
            .await
            .map_err(|e| Error::Store(format!("waiting for the store: {e}")))?
    }
}

type Reply = mpsc::Sender<std::result::Result<(), String>>;

/// The database and its writer thread.
pub struct Store {
    /// None once closed.
    db: Option<Arc<Database>>,
    queue: Option<mpsc::Sender<(Changes, Option<Reply>)>>,
    writer: Option<JoinHandle<()>>,
    /// Set once a write failed: memory is then ahead of disk, so every
    /// later change is refused (and nothing more written) until the
    /// campaign is reopened from disk.
    failed: Arc<Mutex<Option<String>>>,
}

/// Everything read back at start.
#[derive(Default)]
pub struct Loaded {
    pub meta: Vec<(String, Vec<u8>)>,
    pub tasks: Vec<(u64, Vec<u8>)>,
    pub observations: Vec<(u64, Vec<u8>)>,
    pub actions: Vec<(u64, Vec<u8>)>,
    pub shards: Vec<(String, Vec<u8>)>,
    pub workers: Vec<(String, Vec<u8>)>,
    pub encoder_versions: Vec<u32>,
}

impl Store {
    /// Opens (or creates) the database at `path` and starts its writer.
    pub fn open(path: &Path) -> Result<Self> {
        let db = Database::create(path)?;
        let txn = db.begin_write()?;
        {
            txn.open_table(META)?;
            txn.open_table(TASKS)?;
            txn.open_table(OBSERVATIONS)?;
            txn.open_table(ACTIONS)?;
            txn.open_table(SHARDS)?;
            txn.open_table(WORKERS)?;
            txn.open_table(ENCODERS)?;
        }
        txn.commit()?;
        let db = Arc::new(db);
        let failed = Arc::new(Mutex::new(None));
        let (tx, rx) = mpsc::channel();
        let writer = {
            let db = Arc::clone(&db);
            let failed = Arc::clone(&failed);
            std::thread::Builder::new()
                .name("store-writer".into())
                .spawn(move || write_loop(&db, &rx, &failed))
                .map_err(|e| Error::Store(format!("starting the writer: {e}")))?
        };
        Ok(Self {
            db: Some(db),
            queue: Some(tx),
            writer: Some(writer),
            failed,
        })
    }

    /// An error if an earlier write failed.
    pub fn check(&self) -> Result<()> {
        match self.failure() {
            Some(m) => Err(Error::Store(refusal(&m))),
            None => Ok(()),
        }
    }

    /// What the write that failed said, if one did.
    pub fn failure(&self) -> Option<String> {
        self.failed
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Writes what is still queued (unless a write failed), stops the
    /// writer and releases the database file, so that it can be opened
    /// again. Later calls answer that the store is closed.
    pub fn close(&mut self) {
        self.queue.take();
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
        self.db.take();
    }

    fn db(&self) -> Result<&Database> {
        self.db
            .as_deref()
            .ok_or_else(|| Error::Store("the store is closed".into()))
    }

    /// Queues `c`; durable changes come with a receipt to wait on.
    pub fn submit(&self, c: Changes) -> Result<Option<Durable>> {
        self.check()?;
        if c.is_empty() && !c.durable {
            return Ok(None);
        }
        let queue = self
            .queue
            .as_ref()
            .ok_or_else(|| Error::Store("the store is closed".into()))?;
        let (reply, receipt) = if c.durable {
            let (tx, rx) = mpsc::channel();
            (Some(tx), Some(Durable(rx)))
        } else {
            (None, None)
        };
        queue
            .send((c, reply))
            .map_err(|_| Error::Store("the store's writer stopped".into()))?;
        Ok(receipt)
    }

    /// Queues `c` and, if durable, waits until it is on disk.
    pub fn apply(&self, c: Changes) -> Result<()> {
        match self.submit(c)? {
            Some(d) => d.wait(),
            None => Ok(()),
        }
    }

    /// Reads every record.
    pub fn load(&self) -> Result<Loaded> {
        let txn = self.db()?.begin_read()?;
        let mut out = Loaded::default();
        for row in txn.open_table(META)?.iter()? {
            let (k, v) = row?;
            out.meta.push((k.value().to_string(), v.value().to_vec()));
        }
        for (table, into) in [
            (TASKS, &mut out.tasks),
            (OBSERVATIONS, &mut out.observations),
            (ACTIONS, &mut out.actions),
        ] {
            for row in txn.open_table(table)?.iter()? {
                let (k, v) = row?;
                into.push((k.value(), v.value().to_vec()));
            }
        }
        for (table, into) in [(SHARDS, &mut out.shards), (WORKERS, &mut out.workers)] {
            for row in txn.open_table(table)?.iter()? {
                let (k, v) = row?;
                into.push((k.value().to_string(), v.value().to_vec()));
            }
        }
        for row in txn.open_table(ENCODERS)?.iter()? {
            let (k, _) = row?;
            out.encoder_versions.push(k.value());
        }
        Ok(out)
    }

    /// The bytes of an encoder version.
    pub fn encoder(&self, version: u32) -> Result<Option<Vec<u8>>> {
        let txn = self.db()?.begin_read()?;
        let t = txn.open_table(ENCODERS)?;
        Ok(t.get(version)?.map(|v| v.value().to_vec()))
    }
}

impl Drop for Store {
    /// Writes what is still queued, then closes the database.
    fn drop(&mut self) {
        self.close();
    }
}

/// What every change is answered after a failed write.
fn refusal(failure: &str) -> String {
    format!(
        "a write failed ({failure}); changes are refused until the coordinator can write again (it retries every second)"
    )
}

fn write_loop(
    db: &Database,
    rx: &mpsc::Receiver<(Changes, Option<Reply>)>,
    failed: &Mutex<Option<String>>,
) {
    while let Ok(first) = rx.recv() {
        // Group commit: everything queued meanwhile goes into this one.
        let mut merged = Changes::default();
        let mut replies = Vec::new();
        for (c, reply) in std::iter::once(first).chain(rx.try_iter()) {
            merged.merge(c);
            replies.extend(reply);
        }
        // After a failure memory is ahead of disk: writing later changes
        // (task tallies that include uncommitted counts) would put that on
        // disk too. Nothing more is written until the campaign reopens.
        // Only this thread sets it, and it is not held while writing (the
        // campaign's steps check it under their lock).
        let earlier = failed.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let result = match earlier {
            Some(m) => Err(refusal(&m)),
            None => write(db, merged).map_err(|e| {
                let m = e.to_string();
                tracing::error!("store write failed: {m}");
                *failed.lock().unwrap_or_else(|e| e.into_inner()) = Some(m.clone());
                refusal(&m)
            }),
        };
        for r in replies {
            let _ = r.send(result.clone());
        }
    }
}

fn write(db: &Database, c: Changes) -> Result<()> {
    let mut txn = db.begin_write()?;
    txn.set_durability(if c.durable {
        Durability::Immediate
    } else {
        Durability::None
    })?;
    {
        let mut t = txn.open_table(META)?;
        for (k, v) in &c.meta {
            t.insert(k.as_str(), v.as_slice())?;
        }
        for (table, rows) in [
            (TASKS, &c.tasks),
            (OBSERVATIONS, &c.observations),
            (ACTIONS, &c.actions),
        ] {
            let mut t = txn.open_table(table)?;
            for (k, v) in rows {
                t.insert(*k, v.as_slice())?;
            }
        }
        for (table, rows) in [(SHARDS, &c.shards), (WORKERS, &c.workers)] {
            let mut t = txn.open_table(table)?;
            for (k, v) in rows {
                t.insert(k.as_str(), v.as_slice())?;
            }
        }
        let mut t = txn.open_table(WORKERS)?;
        for k in &c.removed_workers {
            t.remove(k.as_str())?;
        }
        let mut t = txn.open_table(ENCODERS)?;
        for (k, v) in &c.encoders {
            t.insert(*k, v.as_slice())?;
        }
    }
    txn.commit()?;
    Ok(())
}

/// Decodes a JSON record.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T> {
    Ok(serde_json::from_slice(bytes)?)
}
