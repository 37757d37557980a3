//! Recovery of a shard cut short (a crashed writer's `.tmp`, a partial
//! copy): the mcap crate has no recover, so this streams the input with
//! `IgnoreEndMagic`, copies every complete task and interaction group to a
//! new shard, and stops at the first error. The open chunk of a crashed
//! writer is lost; every interaction copied is complete.

use std::collections::HashSet;
use std::path::Path;

use serde::Serialize;

use crate::error::Result;
use crate::group::{Event, GroupMeta};
use crate::reader::map_shard;
use crate::shard_file::{FileOptions, ShardFile};
use crate::stream::{Groups, Messages, keep_all};

/// What [`recover`] did.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct RecoveryReport {
    /// Messages copied to the output.
    pub messages: u64,
    /// Complete interactions copied.
    pub interactions: u64,
    /// Task observations copied.
    pub tasks: u64,
    /// Groups dropped because parts were missing (or their task was).
    pub dropped_groups: u64,
    /// The input's size.
    pub bytes_in: u64,
    /// The output's size.
    pub bytes_out: u64,
    /// Whether the input ended in an error (truncated or corrupt) rather
    /// than at its data end.
    pub truncated: bool,
    /// The error the input stopped at, if any.
    pub stopped_at: Option<String>,
    /// Why groups were dropped (the first few).
    pub dropped_reasons: Vec<String>,
}

/// How many drop reasons a report keeps.
const MAX_REASONS: usize = 10;

/// Copies the complete groups of `input` to a new committed shard at
/// `output` (written as `output.tmp`, then renamed).
///
/// # Errors
/// [`crate::Error::NotAShard`] if the input is not MCAP at all;
/// [`crate::Error::AlreadyExists`] if `output` exists; I/O and MCAP errors of the
/// output.
pub fn recover(input: impl AsRef<Path>, output: impl AsRef<Path>) -> Result<RecoveryReport> {
    let input = input.as_ref();
    let mmap = map_shard(input)?;
    // IgnoreEndMagic, as `mcap::MessageStream` would be asked for; see
    // `Messages` for why not that stream itself.
    let stream = Messages::new(&mmap, true);
    let options = FileOptions {
        chunk_bytes: 1 << 20,
        compression_level: 0,
    };
    let mut out = ShardFile::create(output.as_ref().to_owned(), options, 0)?;
    let mut groups = Groups::new(input, stream, keep_all);
    let mut report = RecoveryReport {
        messages: 0,
        interactions: 0,
        tasks: 0,
        dropped_groups: 0,
        bytes_in: mmap.len() as u64,
        bytes_out: 0,
        truncated: false,
        stopped_at: None,
        dropped_reasons: Vec::new(),
    };
    let note_drop = |report: &mut RecoveryReport, reason: String| {
        report.dropped_groups += 1;
        if report.dropped_reasons.len() < MAX_REASONS {
            report.dropped_reasons.push(reason);
        }
    };
    let mut tasks_copied: HashSet<String> = HashSet::new();
    for event in &mut groups {
        let group = match event {
            Ok(Event::Complete(group)) => group,
            Ok(Event::Incomplete {
                kind,
                sequence,
                reason,
            }) => {
                note_drop(&mut report, format!("{kind:?} {sequence}: {reason}"));
                continue;
            }
            Ok(Event::Malformed { topic, reason }) => {
                note_drop(&mut report, format!("{}: {reason}", topic.name()));
                continue;
            }
            Err(e) => {
                report.truncated = true;
                report.stopped_at = Some(e.to_string());
                break;
            }
        };
        match &group.meta {
            GroupMeta::Task(m) => {
                out.write_group(&group.messages)?;
                out.count_task(&m.task_id);
                tasks_copied.insert(m.task_id.clone());
                report.tasks += 1;
            }
            GroupMeta::Interaction(m) if tasks_copied.contains(&m.task_id) => {
                out.write_group(&group.messages)?;
                out.count_interaction(&m.task_id, m.label);
                report.interactions += 1;
            }
            GroupMeta::Interaction(m) => {
                note_drop(
                    &mut report,
                    format!(
                        "interaction {}: task {:?} was not recovered",
                        m.index_in_shard, m.task_id
                    ),
                );
                continue;
            }
        }
        report.messages += group.messages.len() as u64;
    }
    // A stream can also end cleanly at a record boundary short of the
    // summary: only a readable summary says the input was whole.
    if !crate::guard::summary_fits(&mmap[..])
        || !matches!(mcap::Summary::read(&mmap[..]), Ok(Some(_)))
    {
        report.truncated = true;
    }
    let info = out.commit()?;
    report.bytes_out = info.bytes;
    Ok(report)
}
