//! `actaim shards`: look into MCAP shards, and recover one cut short.

use std::path::PathBuf;

use actaim_shards::{inspect, recover};
use clap::Subcommand;
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};

#[derive(Subcommand, Debug)]
pub enum ShardsCommand {
    /// Interactions per task, label balance, sizes, time range.
    Inspect {
        /// A shard file or a folder of committed shards.
        path: PathBuf,
        /// One JSON object instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Copy every complete interaction of a shard cut short by a crash.
    Recover {
        /// The damaged shard.
        input: PathBuf,
        /// The recovered shard to write.
        output: PathBuf,
    },
}

pub fn run(cmd: ShardsCommand) -> anyhow::Result<()> {
    match cmd {
        ShardsCommand::Inspect { path, json } => {
            let r = inspect(&path)?;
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
        ShardsCommand::Recover { input, output } => {
            let r = recover(&input, &output)?;
            println!(
                "recovered {} interactions and {} task observations ({} messages) from {} into {}; {} incomplete groups dropped{}",
                r.interactions,
                r.tasks,
                r.messages,
                input.display(),
                output.display(),
                r.dropped_groups,
                r.stopped_at
                    .map(|e| format!("; the input stopped at: {e}"))
                    .unwrap_or_default()
            );
            Ok(())
        }
    }
}
