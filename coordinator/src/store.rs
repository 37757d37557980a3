//! The durable store: redb tables of JSON records. The coordinator keeps its
//! state in memory and writes every change here in the same step, in one
//! transaction; on start it reads everything back.
//!
//! Durability: hand-outs (leases) commit without fsync, results that count
//! (shard commits, encoders) commit durably, and redb then persists every
//! earlier commit too. A crash can lose only recent hand-outs: their actions
//! are pending again after restart and a worker's late report for a lost
//! lease is refused, so nothing counts twice.

use std::path::Path;

use redb::{Database, Durability, ReadableDatabase, ReadableTable, TableDefinition};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::Result;

pub(crate) const META: TableDefinition<&str, &[u8]> = TableDefinition::new("meta");
pub(crate) const TASKS: TableDefinition<u64, &[u8]> = TableDefinition::new("tasks");
pub(crate) const ACTIONS: TableDefinition<u64, &[u8]> = TableDefinition::new("actions");
pub(crate) const LEASES: TableDefinition<u64, &[u8]> = TableDefinition::new("leases");
pub(crate) const SHARDS: TableDefinition<&str, &[u8]> = TableDefinition::new("shards");
pub(crate) const WORKERS: TableDefinition<&str, &[u8]> = TableDefinition::new("workers");
pub(crate) const ENCODERS: TableDefinition<u32, &[u8]> = TableDefinition::new("encoders");

/// One batch of writes.
#[derive(Default)]
pub struct Changes {
    meta: Vec<(String, Vec<u8>)>,
    tasks: Vec<(u64, Vec<u8>)>,
    actions: Vec<(u64, Vec<u8>)>,
    leases: Vec<(u64, Vec<u8>)>,
    shards: Vec<(String, Vec<u8>)>,
    workers: Vec<(String, Vec<u8>)>,
    encoders: Vec<(u32, Vec<u8>)>,
    /// Whether the commit must be on disk before it returns.
    pub durable: bool,
}

impl Changes {
    /// Changes that must be on disk when `apply` returns.
    pub fn durable() -> Self {
        Self {
            durable: true,
            ..Self::default()
        }
    }

    pub fn meta(&mut self, key: &str, v: &impl Serialize) -> Result<()> {
        self.meta.push((key.into(), serde_json::to_vec(v)?));
        Ok(())
    }
    pub fn task(&mut self, id: usize, v: &impl Serialize) -> Result<()> {
        self.tasks.push((id as u64, serde_json::to_vec(v)?));
        Ok(())
    }
    pub fn action(&mut self, id: u64, v: &impl Serialize) -> Result<()> {
        self.actions.push((id, serde_json::to_vec(v)?));
        Ok(())
    }
    pub fn lease(&mut self, id: u64, v: &impl Serialize) -> Result<()> {
        self.leases.push((id, serde_json::to_vec(v)?));
        Ok(())
    }
    pub fn shard(&mut self, key: &str, v: &impl Serialize) -> Result<()> {
        self.shards.push((key.into(), serde_json::to_vec(v)?));
        Ok(())
    }
    pub fn worker(&mut self, id: &str, v: &impl Serialize) -> Result<()> {
        self.workers.push((id.into(), serde_json::to_vec(v)?));
        Ok(())
    }
    pub fn encoder(&mut self, version: u32, bytes: Vec<u8>) {
        self.encoders.push((version, bytes));
    }
}

/// The database.
pub struct Store {
    db: Database,
}

/// Everything read back at start.
#[derive(Default)]
pub struct Loaded {
    pub meta: Vec<(String, Vec<u8>)>,
    pub tasks: Vec<(u64, Vec<u8>)>,
    pub actions: Vec<(u64, Vec<u8>)>,
    pub leases: Vec<(u64, Vec<u8>)>,
    pub shards: Vec<(String, Vec<u8>)>,
    pub workers: Vec<(String, Vec<u8>)>,
    pub encoder_versions: Vec<u32>,
}

impl Store {
    /// Opens (or creates) the database at `path`.
    pub fn open(path: &Path) -> Result<Self> {
        let db = Database::create(path)?;
        let txn = db.begin_write()?;
        {
            txn.open_table(META)?;
            txn.open_table(TASKS)?;
            txn.open_table(ACTIONS)?;
            txn.open_table(LEASES)?;
            txn.open_table(SHARDS)?;
            txn.open_table(WORKERS)?;
            txn.open_table(ENCODERS)?;
        }
        txn.commit()?;
        Ok(Self { db })
    }

    /// Writes a batch of changes in one transaction.
    pub fn apply(&self, c: Changes) -> Result<()> {
        let mut txn = self.db.begin_write()?;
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
            let mut t = txn.open_table(TASKS)?;
            for (k, v) in &c.tasks {
                t.insert(*k, v.as_slice())?;
            }
            let mut t = txn.open_table(ACTIONS)?;
            for (k, v) in &c.actions {
                t.insert(*k, v.as_slice())?;
            }
            let mut t = txn.open_table(LEASES)?;
            for (k, v) in &c.leases {
                t.insert(*k, v.as_slice())?;
            }
            let mut t = txn.open_table(SHARDS)?;
            for (k, v) in &c.shards {
                t.insert(k.as_str(), v.as_slice())?;
            }
            let mut t = txn.open_table(WORKERS)?;
            for (k, v) in &c.workers {
                t.insert(k.as_str(), v.as_slice())?;
            }
            let mut t = txn.open_table(ENCODERS)?;
            for (k, v) in &c.encoders {
                t.insert(*k, v.as_slice())?;
            }
        }
        txn.commit()?;
        Ok(())
    }

    /// Reads every record.
    pub fn load(&self) -> Result<Loaded> {
        let txn = self.db.begin_read()?;
        let mut out = Loaded::default();
        for row in txn.open_table(META)?.iter()? {
            let (k, v) = row?;
            out.meta.push((k.value().to_string(), v.value().to_vec()));
        }
        for row in txn.open_table(TASKS)?.iter()? {
            let (k, v) = row?;
            out.tasks.push((k.value(), v.value().to_vec()));
        }
        for row in txn.open_table(ACTIONS)?.iter()? {
            let (k, v) = row?;
            out.actions.push((k.value(), v.value().to_vec()));
        }
        for row in txn.open_table(LEASES)?.iter()? {
            let (k, v) = row?;
            out.leases.push((k.value(), v.value().to_vec()));
        }
        for row in txn.open_table(SHARDS)?.iter()? {
            let (k, v) = row?;
            out.shards.push((k.value().to_string(), v.value().to_vec()));
        }
        for row in txn.open_table(WORKERS)?.iter()? {
            let (k, v) = row?;
            out.workers
                .push((k.value().to_string(), v.value().to_vec()));
        }
        for row in txn.open_table(ENCODERS)?.iter()? {
            let (k, _) = row?;
            out.encoder_versions.push(k.value());
        }
        Ok(out)
    }

    /// The bytes of an encoder version.
    pub fn encoder(&self, version: u32) -> Result<Option<Vec<u8>>> {
        let txn = self.db.begin_read()?;
        let t = txn.open_table(ENCODERS)?;
        Ok(t.get(version)?.map(|v| v.value().to_vec()))
    }
}

/// Decodes a JSON record.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T> {
    Ok(serde_json::from_slice(bytes)?)
}
