//! A buffered file writer that knows how many bytes it has written, so the
//! shard writer can rotate by size without asking the file system.

use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// `BufWriter<File>` plus its position and the file's length.
pub(crate) struct CountingWriter {
    inner: BufWriter<File>,
    position: u64,
    /// Shared with the shard file, because the MCAP writer owns this
    /// writer and offers no way to look at it while open.
    len: Arc<AtomicU64>,
}

impl CountingWriter {
    /// Wraps a new, empty file.
    pub(crate) fn new(file: File) -> Self {
        Self {
            // Large enough for a typical compressed chunk in one write.
            inner: BufWriter::with_capacity(1 << 20, file),
            position: 0,
            len: Arc::new(AtomicU64::new(0)),
        }
    }

    /// A handle on the length of the file once flushed.
    pub(crate) fn len_handle(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.len)
    }

    /// The length of the file once flushed.
    pub(crate) fn len(&self) -> u64 {
        self.len.load(Ordering::Relaxed)
    }

    /// The buffered file, flushed.
    pub(crate) fn into_file(self) -> io::Result<File> {
        self.inner
            .into_inner()
            .map_err(io::IntoInnerError::into_error)
    }
}

impl Write for CountingWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.position += n as u64;
        self.len.fetch_max(self.position, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for CountingWriter {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        // The MCAP writer asks for its position after every chunk; answering
        // that here keeps BufWriter from flushing on each question.
        if pos == SeekFrom::Current(0) {
            return Ok(self.position);
        }
        self.position = self.inner.seek(pos)?;
        Ok(self.position)
    }

    fn stream_position(&mut self) -> io::Result<u64> {
        Ok(self.position)
    }
}
