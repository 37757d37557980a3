//! Length checks before the `mcap` crate parses a record.
//!
//! The crate reserves a length-prefixed string's or byte array's claimed
//! size before it reads it, so four flipped bytes in a record make it ask
//! for 4 GiB (found by `scripts/fuzz shard`; under a memory limit that is
//! an abort, not an error). Every length prefix is checked here against
//! the bytes that are really there first.

use mcap::records::op;

/// A field of a record body, as far as lengths go.
#[derive(Clone, Copy)]
enum Field {
    /// Fixed-size bytes.
    Skip(usize),
    /// u32 length, then that many bytes (a string).
    Str,
    /// u64 length, then that many bytes.
    Bytes64,
    /// u32 byte length, then string pairs.
    StrMap,
    /// u32 byte length, then fixed-size entries (parsed without reserving).
    FixedMap,
}

use Field::{Bytes64, FixedMap, Skip, Str, StrMap};

/// The fields up to the last length-prefixed one; what follows is fixed
/// or the rest of the body.
fn layout(opcode: u8) -> &'static [Field] {
    match opcode {
        op::HEADER => &[Str, Str],
        op::SCHEMA => &[Skip(2), Str, Str, Str],
        op::CHANNEL => &[Skip(4), Str, Str, StrMap],
        op::CHUNK => &[Skip(28), Str, Bytes64],
        op::CHUNK_INDEX => &[Skip(32), FixedMap, Skip(8), Str],
        op::ATTACHMENT => &[Skip(16), Str, Str, Bytes64],
        op::ATTACHMENT_INDEX => &[Skip(40), Str, Str],
        op::METADATA => &[Str, StrMap],
        op::METADATA_INDEX => &[Skip(16), Str],
        _ => &[],
    }
}

/// Takes `n` bytes off the front of `body`, if it holds them.
fn take<'a>(body: &mut &'a [u8], n: u64) -> Option<&'a [u8]> {
    let n = usize::try_from(n).ok()?;
    if n > body.len() {
        return None;
    }
    let (head, rest) = body.split_at(n);
    *body = rest;
    Some(head)
}

fn length(body: &mut &[u8], bytes: usize) -> Option<u64> {
    let raw = take(body, bytes as u64)?;
    let mut le = [0u8; 8];
    le[..bytes].copy_from_slice(raw);
    Some(u64::from_le_bytes(le))
}

fn fits(mut body: &[u8], fields: &[Field]) -> Option<()> {
    for field in fields {
        match *field {
            Skip(n) => {
                take(&mut body, n as u64)?;
            }
            Str => {
                let n = length(&mut body, 4)?;
                take(&mut body, n)?;
            }
            Bytes64 => {
                let n = length(&mut body, 8)?;
                take(&mut body, n)?;
            }
            StrMap => {
                let n = length(&mut body, 4)?;
                let mut map = take(&mut body, n)?;
                while !map.is_empty() {
                    for _ in 0..2 {
                        let n = length(&mut map, 4)?;
                        take(&mut map, n)?;
                    }
                }
            }
            FixedMap => {
                let n = length(&mut body, 4)?;
                take(&mut body, n)?;
            }
        }
    }
    Some(())
}

/// Whether every length prefix of the record `opcode`/`body` fits in it.
pub(crate) fn record_fits(opcode: u8, body: &[u8]) -> bool {
    fits(body, layout(opcode)).is_some()
}

/// Whether the records from `start` to `end` of `buf` (op u8, length u64,
/// body) stay inside it and each fits.
fn records_fit(buf: &[u8], start: u64, end: u64) -> bool {
    let (Ok(start), Ok(end)) = (usize::try_from(start), usize::try_from(end)) else {
        return false;
    };
    if start > end || end > buf.len() {
        return false;
    }
    let mut rest = &buf[start..end];
    while !rest.is_empty() {
        let Some(opcode) = take(&mut rest, 1).map(|b| b[0]) else {
            return false;
        };
        let Some(body) = length(&mut rest, 8).and_then(|n| take(&mut rest, n)) else {
            return false;
        };
        if !record_fits(opcode, body) {
            return false;
        }
    }
    true
}

/// The footer's size: opcode, length, summary start, summary offset
/// start, CRC.
const FOOTER_RECORD: usize = 1 + 8 + 8 + 8 + 4;
/// The magic at the end of the file.
const MAGIC: usize = 8;

/// Whether `mcap::Summary::read` may parse `buf`'s summary section: the
/// footer's summary start and every record between it and the footer
/// check out. A file without a footer or summary passes (the crate then
/// reads nothing).
pub(crate) fn summary_fits(buf: &[u8]) -> bool {
    let Some(footer) = buf.len().checked_sub(MAGIC + FOOTER_RECORD) else {
        return true;
    };
    if buf[footer] != op::FOOTER {
        return true;
    }
    let mut fields = &buf[footer + 9..];
    let Some(summary_start) = length(&mut fields, 8) else {
        return false;
    };
    summary_start == 0 || records_fit(buf, summary_start, footer as u64)
}

/// Whether the record of `length` bytes at `offset` of `buf` fits.
pub(crate) fn record_at_fits(buf: &[u8], offset: u64, length: u64) -> bool {
    offset
        .checked_add(length)
        .is_some_and(|end| records_fit(buf, offset, end))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &[u8]) -> Vec<u8> {
        let mut v = (s.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(s);
        v
    }

    #[test]
    fn a_string_longer_than_its_record_is_caught() {
        let mut header = string(b"actaim-shards");
        header.extend(string(b"lib"));
        assert!(record_fits(op::HEADER, &header));
        // The fuzzer's input: a profile claiming 0xffffffd3 bytes.
        let mut bad = 0xffff_ffd3u32.to_le_bytes().to_vec();
        bad.extend_from_slice(b"actaim-shards 0.1.0");
        assert!(!record_fits(op::HEADER, &bad));
        assert!(!record_fits(op::HEADER, &header[..header.len() - 1]));
    }

    #[test]
    fn a_metadata_map_is_walked_entry_by_entry() {
        let mut map = string(b"k");
        map.extend(string(b"v"));
        let mut record = string(b"name");
        record.extend((map.len() as u32).to_le_bytes());
        record.extend(&map);
        assert!(record_fits(op::METADATA, &record));
        // An inner value that claims more than the map holds.
        let n = record.len();
        record[n - 5] = 200;
        assert!(!record_fits(op::METADATA, &record));
    }

    #[test]
    fn messages_and_unknown_records_have_nothing_to_check() {
        assert!(record_fits(op::MESSAGE, &[]));
        assert!(record_fits(0x80, &[1, 2, 3]));
    }
}
