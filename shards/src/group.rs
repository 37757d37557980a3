//! Grouping a shard's message stream back into task observations and
//! interactions, and deciding which groups are complete.
//!
//! The writer writes each group's messages contiguously, all with the
//! group's MCAP `sequence` number, and the group's meta message last. So a
//! reader in file order holds at most one open group: a message of another
//! group, or the end of the stream, closes it as incomplete. A group is
//! complete when its meta message arrives and every part the meta announces
//! is there exactly once; incomplete groups are dropped, never half-read.

use std::borrow::Cow;

use crate::meta::{InteractionMeta, TaskMeta};
use crate::topic::{GroupKind, Topic};

/// One message of a known topic, owned.
#[derive(Clone, Debug)]
pub(crate) struct RawMessage {
    pub topic: Topic,
    pub sequence: u32,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
}

/// The parsed meta message of a complete group.
#[derive(Clone, Debug)]
pub(crate) enum GroupMeta {
    Task(TaskMeta),
    Interaction(InteractionMeta),
}

/// A complete group: its meta and all its messages in file order (meta
/// last).
#[derive(Clone, Debug)]
pub(crate) struct RawGroup {
    pub meta: GroupMeta,
    pub messages: Vec<RawMessage>,
}

impl RawGroup {
    /// The data of the only message of `topic`, if any.
    pub(crate) fn one(&self, topic: Topic) -> Option<&[u8]> {
        self.messages
            .iter()
            .find(|m| m.topic == topic)
            .map(|m| m.data.as_slice())
    }

    /// The messages of `topic`, in order.
    pub(crate) fn all(&self, topic: Topic) -> impl Iterator<Item = &RawMessage> {
        self.messages.iter().filter(move |m| m.topic == topic)
    }
}

/// What pushing a message produced.
#[derive(Debug)]
pub(crate) enum Event {
    /// A group closed complete (boxed: it is far larger than the others).
    Complete(Box<RawGroup>),
    /// A group closed with parts missing or repeated: dropped.
    Incomplete {
        kind: GroupKind,
        sequence: u32,
        reason: String,
    },
    /// A group's meta message is not valid JSON of its schema.
    Malformed { topic: Topic, reason: String },
}

struct Pending {
    kind: GroupKind,
    sequence: u32,
    messages: Vec<RawMessage>,
}

/// The grouping state machine (see the module docs).
#[derive(Default)]
pub(crate) struct Grouper {
    pending: Option<Pending>,
}

impl Grouper {
    /// Feeds the next message in file order; returns the groups it closed.
    pub(crate) fn push(&mut self, msg: RawMessage, out: &mut Vec<Event>) {
        let kind = msg.topic.group();
        if let Some(p) = &self.pending
            && (p.kind != kind || p.sequence != msg.sequence)
        {
            out.extend(self.close_incomplete("a message of another group came first"));
        }
        let is_meta = msg.topic.is_meta();
        let sequence = msg.sequence;
        self.pending
            .get_or_insert_with(|| Pending {
                kind,
                sequence,
                messages: Vec::new(),
            })
            .messages
            .push(msg);
        if is_meta && let Some(p) = self.pending.take() {
            out.push(close(p));
        }
    }

    /// Closes the open group, if any, at the end of the stream.
    pub(crate) fn finish(&mut self) -> Option<Event> {
        self.close_incomplete("the stream ended first")
    }

    fn close_incomplete(&mut self, why: &str) -> Option<Event> {
        self.pending.take().map(|p| Event::Incomplete {
            kind: p.kind,
            sequence: p.sequence,
            reason: format!("{} message(s) without their meta: {why}", p.messages.len()),
        })
    }
}

fn count(messages: &[RawMessage], topic: Topic) -> usize {
    messages.iter().filter(|m| m.topic == topic).count()
}

/// Validates a group whose meta message just arrived.
fn close(p: Pending) -> Event {
    let Some(meta_msg) = p.messages.last() else {
        return Event::Incomplete {
            kind: p.kind,
            sequence: p.sequence,
            reason: "empty group".to_owned(),
        };
    };
    let topic = meta_msg.topic;
    let parsed = match p.kind {
        GroupKind::Task => serde_json::from_slice::<TaskMeta>(&meta_msg.data).map(GroupMeta::Task),
        GroupKind::Interaction => {
            serde_json::from_slice::<InteractionMeta>(&meta_msg.data).map(GroupMeta::Interaction)
        }
    };
    let meta = match parsed {
        Ok(meta) => meta,
        Err(e) => {
            return Event::Malformed {
                topic,
                reason: e.to_string(),
            };
        }
    };
    let (expected, own_sequence): (Vec<(Topic, usize)>, u32) = match &meta {
        GroupMeta::Task(m) => (
            vec![
                (Topic::TaskDepth, 1),
                (Topic::TaskLabels, 1),
                (Topic::TaskCloud, 1),
                (Topic::TaskTsdf, 1),
                (Topic::TaskMeta, 1),
            ],
            m.ordinal,
        ),
        GroupMeta::Interaction(m) => (
            vec![
                (Topic::InteractionDepth, 1),
                (Topic::InteractionLabels, 1),
                (Topic::Gripper, m.gripper_poses as usize),
                (Topic::GroundTruth, 1),
                (Topic::InteractionMeta, 1),
            ],
            m.index_in_shard,
        ),
    };
    let mut problems: Vec<Cow<'static, str>> = expected
        .iter()
        .filter_map(|&(t, n)| {
            let got = count(&p.messages, t);
            (got != n).then(|| format!("{got} {} message(s), expected {n}", t.name()).into())
        })
        .collect();
    if own_sequence != p.sequence {
        problems.push(format!("meta says {own_sequence}, sequence is {}", p.sequence).into());
    }
    if problems.is_empty() {
        Event::Complete(Box::new(RawGroup {
            meta,
            messages: p.messages,
        }))
    } else {
        Event::Incomplete {
            kind: p.kind,
            sequence: p.sequence,
            reason: problems.join("; "),
        }
    }
}
