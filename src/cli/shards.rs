//! `actaim shards`: look into MCAP shards, recover one cut short, and
//! collect a store's garbage; each takes a local path or a store URL.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use actaim_shards::{inspect, recover};
use actaim_store::{Location, S3Options, ShardStore, split_object_url};
use anyhow::Context;
use clap::Subcommand;
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};

use super::access::AccessArgs;
use super::collect::runtime;
use super::store::{S3Args, committed_list};
use actaim_worker::client::Access;

#[derive(Subcommand, Debug)]
pub enum ShardsCommand {
    /// Interactions per task, label balance, sizes, time range.
    Inspect {
        /// A shard or a store of committed shards: a path, file:// or s3://
        /// URL (of one object, or of a store).
        path: String,
        /// One JSON object instead of the tables.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        s3: S3Args,
    },
    /// Copy every complete interaction of a shard cut short by a crash.
    Recover {
        /// The damaged shard: a path or an object URL.
        input: String,
        /// The recovered shard to write (a local file).
        output: PathBuf,
        #[command(flatten)]
        s3: S3Args,
    },
    /// EVALUATION ONLY: the round-0 labels' agreement with the ground
    /// truth at other label thresholds (relative lambdas), from the stored
    /// embedding changes and the encoder's change unit: how the default
    /// relative lambda was chosen.
    Labels {
        /// A folder of committed shards (a run folder's shards/).
        path: PathBuf,
        /// The encoder bundle that labeled them.
        #[arg(long)]
        encoder: PathBuf,
        /// Relative lambdas to try.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "0.2,0.25,0.3,0.35,0.4,0.45,0.5,0.6,0.75,1"
        )]
        relative: Vec<f32>,
        /// One JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Read every shard a coordinator committed, as the trainer does
    /// (checksum, decode), and count its interactions and action ids: what
    /// the data really holds. Fails if a shard is unreadable or an action
    /// appears twice.
    Verify {
        /// The coordinator whose committed list is read.
        #[arg(long)]
        coordinator: String,
        /// One JSON object instead of the line.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        s3: S3Args,
        #[command(flatten)]
        access: AccessArgs,
    },
    /// List the objects of a store that no shard committed at the
    /// coordinator names (uploads of workers killed before their commit),
    /// and committed shards still waiting under pending/; with --delete,
    /// remove the former and promote the latter.
    Gc {
        /// The coordinator whose committed list is the truth.
        #[arg(long)]
        coordinator: String,
        /// The store: a folder, file:///abs/dir or s3://bucket/prefix.
        #[arg(long)]
        store: String,
        /// Remove the orphans and promote committed shards left pending.
        #[arg(long)]
        delete: bool,
        /// Leave pending uploads younger than this alone (a live worker
        /// may be about to commit them).
        #[arg(long, default_value_t = 900)]
        min_age_s: u64,
        /// One JSON object instead of the table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        s3: S3Args,
        #[command(flatten)]
        access: AccessArgs,
    },
}

pub fn run(cmd: ShardsCommand) -> anyhow::Result<()> {
    match cmd {
        ShardsCommand::Inspect { path, json, s3 } => {
            let local = Local::of(&path, &s3.options())?;
            let r = inspect(local.path())?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
                return Ok(());
            }
            let mut t = Table::new();
            t.load_preset(UTF8_FULL_CONDENSED);
            t.set_header(["task", "interactions", "positives"]);
            for task in &r.tasks {
                t.add_row([
                    task.task_id.clone(),
                    task.interactions.to_string(),
                    task.positives.to_string(),
                ]);
            }
            println!("{t}");
            println!(
                "{} interactions in {} tasks and {} shards ({:.1} MiB, {:.0} bytes each); {} positive ({:.1} %)",
                r.interactions,
                r.task_count,
                r.shard_count,
                r.bytes as f64 / (1 << 20) as f64,
                r.bytes_per_interaction,
                r.positives,
                100.0 * r.positive_fraction
            );
            if let (Some(a), Some(b)) = (r.start_time_ns, r.end_time_ns) {
                println!(
                    "log time {a} .. {b} ns ({:.1} s)",
                    (b.saturating_sub(a)) as f64 / 1e9
                );
            }
            Ok(())
        }
        ShardsCommand::Recover { input, output, s3 } => {
            let local = Local::of(&input, &s3.options())?;
            let r = recover(local.path(), &output)?;
            println!(
                "recovered {} interactions and {} task observations ({} messages) from {} into {}; {} incomplete groups dropped{}",
                r.interactions,
                r.tasks,
                r.messages,
                input,
                output.display(),
                r.dropped_groups,
                r.stopped_at
                    .map(|e| format!("; the input stopped at: {e}"))
                    .unwrap_or_default()
            );
            Ok(())
        }
        ShardsCommand::Labels {
            path,
            encoder,
            relative,
            json,
        } => {
            let (unit, rows) = super::label_sweep::sweep(&path, &encoder, &relative)?;
            if json {
                let v = serde_json::json!({ "change_unit": unit, "round0": rows });
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                super::label_sweep::print(unit, &rows);
            }
            Ok(())
        }
        ShardsCommand::Verify {
            coordinator,
            json,
            s3,
            access,
        } => verify(&coordinator, json, &s3.options(), &access.access()?),
        ShardsCommand::Gc {
            coordinator,
            store,
            delete,
            min_age_s,
            json,
            s3,
            access,
        } => gc(&GcArgs {
            coordinator: &coordinator,
            store: &store,
            delete,
            min_age_s,
            json,
            s3: s3.options(),
            access: access.access()?,
        }),
    }
}

/// A shard or store as a local path: itself, or a copy fetched into a
/// temporary folder (kept while this lives).
struct Local {
    path: PathBuf,
    _tmp: Option<tempfile::TempDir>,
}

impl Local {
    fn of(text: &str, s3: &S3Options) -> anyhow::Result<Self> {
        if let Location::Folder(path) = Location::parse(text)? {
            return Ok(Self { path, _tmp: None });
        }
        let tmp = tempfile::tempdir().context("a temporary folder for the fetched shards")?;
        let rt = runtime()?;
        let path = rt.block_on(async {
            if text.ends_with(".mcap") {
                let (root, name) = split_object_url(text)?;
                let store = ShardStore::open(&root, s3)?;
                let file = tmp.path().join(&name);
                let bytes = store.get(&name).await?;
                std::fs::write(&file, &bytes)
                    .with_context(|| format!("writing {}", file.display()))?;
                return anyhow::Ok(file);
            }
            let store = ShardStore::open(text, s3)?;
            store.check(false).await?;
            for o in store.list().await?.committed {
                let bytes = store.get(&o.name).await?;
                let file = tmp.path().join(&o.name);
                std::fs::write(&file, &bytes)
                    .with_context(|| format!("writing {}", file.display()))?;
            }
            anyhow::Ok(tmp.path().to_path_buf())
        })?;
        Ok(Self {
            path,
            _tmp: Some(tmp),
        })
    }

    fn path(&self) -> &Path {
        &self.path
    }
}

struct GcArgs<'a> {
    coordinator: &'a str,
    store: &'a str,
    delete: bool,
    min_age_s: u64,
    json: bool,
    s3: S3Options,
    access: Access,
}

/// One object `gc` has a word about.
#[derive(serde::Serialize)]
struct GcRow {
    url: String,
    bytes: u64,
    age_s: u64,
    /// orphan, pending-young, committed-pending.
    verdict: &'static str,
    /// What --delete did.
    done: Option<&'static str>,
}

/// What `shards verify` found.
#[derive(serde::Serialize)]
struct Verified {
    shards: usize,
    unreadable: Vec<String>,
    interactions: u64,
    distinct_actions: usize,
    duplicated_actions: usize,
}

fn verify(coordinator: &str, json: bool, s3: &S3Options, access: &Access) -> anyhow::Result<()> {
    let entries = committed_list(coordinator, access)?;
    let set = actaim_store::ShardSet::from_entries(
        entries,
        &format!("the shards committed at {coordinator}"),
        s3,
    );
    let mut seen = BTreeSet::new();
    let mut v = Verified {
        shards: set.entries().len(),
        unreadable: Vec::new(),
        interactions: 0,
        distinct_actions: 0,
        duplicated_actions: 0,
    };
    for e in set.entries() {
        let read = set.open(e).map_err(anyhow::Error::from).and_then(|r| {
            r.interactions()
                .map(|i| Ok(i?.interaction.action_index))
                .collect::<anyhow::Result<Vec<u64>>>()
        });
        match read {
            Ok(ids) => {
                v.interactions += ids.len() as u64;
                for id in ids {
                    if !seen.insert(id) {
                        v.duplicated_actions += 1;
                    }
                }
            }
            Err(err) => v.unreadable.push(format!("{}: {err:#}", e.url)),
        }
    }
    v.distinct_actions = seen.len();
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "{} shards committed at {coordinator}: {} interactions, {} distinct actions, {} duplicated, {} unreadable",
            v.shards,
            v.interactions,
            v.distinct_actions,
            v.duplicated_actions,
            v.unreadable.len()
        );
        for u in &v.unreadable {
            println!("unreadable: {u}");
        }
    }
    if !v.unreadable.is_empty() || v.duplicated_actions > 0 {
        anyhow::bail!(
            "{} unreadable shards, {} actions twice",
            v.unreadable.len(),
            v.duplicated_actions
        );
    }
    Ok(())
}

fn gc(a: &GcArgs) -> anyhow::Result<()> {
    let committed: BTreeSet<String> = committed_list(a.coordinator, &a.access)?
        .into_iter()
        .map(|e| e.url)
        .collect();
    let rt = runtime()?;
    let (rows, kept) = rt.block_on(async {
        let store = ShardStore::open(a.store, &a.s3)?;
        store.check(a.delete).await?;
        let listing = store.list().await?;
        let mut rows = Vec::new();
        let mut kept = 0u64;
        for o in &listing.committed {
            if committed.contains(&o.url) {
                kept += 1;
                continue;
            }
            let done = if a.delete {
                store.delete_committed(&o.name).await?;
                Some("deleted")
            } else {
                None
            };
            rows.push(GcRow {
                url: o.url.clone(),
                bytes: o.bytes,
                age_s: o.age_s,
                verdict: "orphan",
                done,
            });
        }
        for o in &listing.pending {
            let (verdict, done) = if committed.contains(&store.object_url(&o.name)) {
                let done = if a.delete {
                    store.promote(&o.name).await?;
                    Some("promoted")
                } else {
                    None
                };
                ("committed-pending", done)
            } else if o.age_s < a.min_age_s {
                ("pending-young", None)
            } else {
                let done = if a.delete {
                    store.delete_pending(&o.name).await?;
                    Some("deleted")
                } else {
                    None
                };
                ("orphan", done)
            };
            rows.push(GcRow {
                url: o.url.clone(),
                bytes: o.bytes,
                age_s: o.age_s,
                verdict,
                done,
            });
        }
        anyhow::Ok((rows, kept))
    })?;
    let orphans = rows.iter().filter(|r| r.verdict == "orphan").count();
    if a.json {
        let v = serde_json::json!({
            "store": a.store,
            "committed_listed": committed.len(),
            "committed_in_place": kept,
            "orphans": orphans,
            "objects": rows,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let mut t = Table::new();
    t.load_preset(UTF8_FULL_CONDENSED);
    t.set_header(["object", "bytes", "age (s)", "verdict", "done"]);
    for r in &rows {
        t.add_row([
            r.url.clone(),
            r.bytes.to_string(),
            r.age_s.to_string(),
            r.verdict.to_owned(),
            r.done.unwrap_or("-").to_owned(),
        ]);
    }
    if !rows.is_empty() {
        println!("{t}");
    }
    println!(
        "{kept} committed shards in place; {orphans} orphans{}",
        if a.delete || orphans == 0 {
            ""
        } else {
            " (rerun with --delete to remove them)"
        }
    );
    Ok(())
}
