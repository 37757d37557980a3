//! Streaming a shard's messages as groups (see [`crate::group`]), shared by
//! the reader, the index scan and recovery.

use std::collections::{HashMap, VecDeque};
use std::path::Path;

use mcap::McapError;
use mcap::records::{MessageHeader, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::error::{Error, Result};
use crate::group::{Event, Grouper, RawMessage};
use crate::topic::Topic;

/// The groups of a message stream, in file order.
pub(crate) struct Groups<'a> {
    path: &'a Path,
    stream: Option<Messages<'a>>,
    grouper: Grouper,
    events: VecDeque<Event>,
    scratch: Vec<Event>,
    /// Which topics' data the consumer needs; the others are counted for
    /// completeness but not copied.
    keep: fn(Topic) -> bool,
    /// Messages read from the stream (of known topics).
    pub messages: u64,
}

impl<'a> Groups<'a> {
    /// Groups of `stream`, a stream over the file at `path`.
    pub(crate) fn new(path: &'a Path, stream: Messages<'a>, keep: fn(Topic) -> bool) -> Self {
        Self {
            path,
            stream: Some(stream),
            grouper: Grouper::default(),
            events: VecDeque::new(),
            scratch: Vec::new(),
            keep,
            messages: 0,
        }
    }
}

/// Keeps every topic's data.
pub(crate) fn keep_all(_: Topic) -> bool {
    true
}

/// Keeps only the meta messages' data.
pub(crate) fn keep_meta(topic: Topic) -> bool {
    topic.is_meta()
}

impl Iterator for Groups<'_> {
    type Item = Result<Event>;

    /// The next group event; an `Err` when the MCAP stream fails, after
    /// which the iterator ends (the open group is then *not* reported, the
    /// caller knows the stream broke).
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(event) = self.events.pop_front() {
                return Some(Ok(event));
            }
            let stream = self.stream.as_mut()?;
            match stream.next() {
                None => {
                    self.stream = None;
                    return self.grouper.finish().map(Ok);
                }
                Some(Err(e)) => {
                    self.stream = None;
                    return Some(Err(Error::mcap(self.path, e)));
                }
                Some(Ok((topic, header, data))) => {
                    self.messages += 1;
                    let data = if (self.keep)(topic) {
                        data.to_vec()
                    } else {
                        Vec::new()
                    };
                    self.grouper.push(
                        RawMessage {
                            topic,
                            sequence: header.sequence,
                            log_time: header.log_time,
                            publish_time: header.publish_time,
                            data,
                        },
                        &mut self.scratch,
                    );
                    self.events.extend(self.scratch.drain(..));
                }
            }
        }
    }
}

/// The largest decompressed chunk accepted (unless the file is larger):
/// this format's chunks hold ~1 MiB plus at most one task's messages.
const MAX_CHUNK_BYTES: usize = 256 << 20;

/// The messages of known topics in an MCAP buffer, in file order.
///
/// `mcap::MessageStream` trusts record lengths inside a decompressed chunk,
/// so a flipped bit can make it allocate exabytes and abort the process.
/// This reader uses the sans-io reader with chunk CRCs checked *before* any
/// record of the chunk is parsed (the writer always stores them) and a
/// bound on chunk sizes, so corrupt input gives an error instead.
pub(crate) struct Messages<'a> {
    buf: &'a [u8],
    reader: LinearReader,
    /// Channel id -> topic, `None` for channels of other formats.
    channels: HashMap<u16, Option<Topic>>,
}

impl<'a> Messages<'a> {
    /// Messages of `buf`; `ignore_end_magic` for files cut short.
    pub(crate) fn new(buf: &'a [u8], ignore_end_magic: bool) -> Self {
        let options = LinearReaderOptions::default()
            .with_skip_end_magic(ignore_end_magic)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(buf.len().max(MAX_CHUNK_BYTES));
        Self {
            buf,
            reader: LinearReader::new_with_options(options),
            channels: HashMap::new(),
        }
    }
}

impl Iterator for Messages<'_> {
    type Item = Result<(Topic, MessageHeader, Vec<u8>), McapError>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some(event) = self.reader.next_event() {
            let (opcode, data) = match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let len = need.min(self.buf.len());
                    self.reader.insert(len).copy_from_slice(&self.buf[..len]);
                    self.reader.notify_read(len);
                    self.buf = &self.buf[len..];
                    continue;
                }
                Ok(LinearReadEvent::Record { data, opcode }) => (opcode, data),
                Err(e) => return Some(Err(e)),
            };
            if !crate::guard::record_fits(opcode, data) {
                return Some(Err(McapError::RecordTooLarge {
                    opcode,
                    len: data.len() as u64,
                }));
            }
            match mcap::parse_record(opcode, data) {
                Ok(Record::Channel(channel)) => {
                    self.channels
                        .insert(channel.id, Topic::from_name(&channel.topic));
                }
                Ok(Record::Message { header, data }) => match self.channels.get(&header.channel_id)
                {
                    Some(Some(topic)) => return Some(Ok((*topic, header, data.into_owned()))),
                    Some(None) => {}
                    None => {
                        return Some(Err(McapError::UnknownChannel(
                            header.sequence,
                            header.channel_id,
                        )));
                    }
                },
                Ok(_) => {}
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}
