//! TFRecord framing: streaming reader and writer with both CRC-32C checks.
//!
//! A record is `u64 length | u32 masked_crc(length) | payload | u32
//! masked_crc(payload)`, little-endian. Files may be gzip-compressed as a
//! whole; [`TfRecordReader::open`] detects that from the gzip magic bytes.

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::Path;

use crate::error::{CrcKind, Error, Result};

const MASK_DELTA: u32 = 0xa282_ead8;
/// The first two bytes of a gzip stream.
pub(crate) const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// The masked CRC-32C that TFRecord stores.
pub fn masked_crc32c(bytes: &[u8]) -> u32 {
    let crc = crc32c::crc32c(bytes);
    crc.rotate_right(15).wrapping_add(MASK_DELTA)
}

/// Reads records one at a time from any byte stream; memory use is one
/// record, whatever the file size.
///
/// After the first error the reader is exhausted: framing cannot be
/// recovered past a corrupt or truncated record.
pub struct TfRecordReader<R> {
    inner: R,
    file: String,
    record: usize,
    failed: bool,
}

impl TfRecordReader<Box<dyn Read + Send>> {
    /// Opens a TFRecord file, uncompressed or gzip-compressed.
    pub fn open(path: &Path) -> Result<Self> {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let mut buffered = BufReader::with_capacity(1 << 16, file);
        let head = io::BufRead::fill_buf(&mut buffered).map_err(|e| Error::io(path, e))?;
        let gzip = head.starts_with(&GZIP_MAGIC);
        let inner: Box<dyn Read + Send> = if gzip {
            Box::new(flate2::read::MultiGzDecoder::new(buffered))
        } else {
            Box::new(buffered)
        };
        Ok(Self::new(inner, path.display().to_string()))
    }
}

/// Reads until `buf` is full or the stream ends; returns the bytes read.
pub(crate) fn read_full(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

impl<R: Read> TfRecordReader<R> {
    /// Wraps a stream; `file` names it in errors.
    pub fn new(inner: R, file: impl Into<String>) -> Self {
        Self {
            inner,
            file: file.into(),
            record: 0,
            failed: false,
        }
    }

    /// The same reader, counting records from `record` (for a stream
    /// opened at a record's byte offset), so that errors name the record's
    /// index in its file.
    pub fn counting_from(mut self, record: usize) -> Self {
        self.record = record;
        self
    }

    /// Index of the next record to be read.
    pub fn position(&self) -> usize {
        self.record
    }

    /// The name used in errors.
    pub fn file(&self) -> &str {
        &self.file
    }

    fn stream_error(&self, e: io::Error, what: &str) -> Error {
        if e.kind() == io::ErrorKind::UnexpectedEof {
            self.truncated(format!("stream ended while reading the {what}"))
        } else {
            Error::Format {
                file: self.file.clone(),
                detail: format!("record {}: cannot read the {what}: {e}", self.record),
            }
        }
    }

    fn truncated(&self, detail: String) -> Error {
        Error::Truncated {
            file: self.file.clone(),
            record: self.record,
            detail,
        }
    }

    fn read_exact_or_truncated(&mut self, buf: &mut [u8], what: &str) -> Result<()> {
        let n = read_full(&mut self.inner, buf).map_err(|e| self.stream_error(e, what))?;
        if n < buf.len() {
            return Err(self.truncated(format!("{what}: {n} of {} bytes present", buf.len())));
        }
        Ok(())
    }

    /// Reads and checks a record header; `Ok(None)` at a clean end of file.
    fn read_header(&mut self) -> Result<Option<u64>> {
        let mut header = [0u8; 12];
        let n = read_full(&mut self.inner, &mut header[..8])
            .map_err(|e| self.stream_error(e, "length"))?;
        if n == 0 {
            return Ok(None);
        }
        if n < 8 {
            return Err(self.truncated(format!("length: {n} of 8 bytes present")));
        }
        self.read_exact_or_truncated(&mut header[8..], "length CRC")?;
        let len_bytes: [u8; 8] = header[..8].try_into().expect("8 bytes");
        let stored = u32::from_le_bytes(header[8..].try_into().expect("4 bytes"));
        let computed = masked_crc32c(&len_bytes);
        if stored != computed {
            if self.record == 0 {
                return Err(Error::Format {
                    file: self.file.clone(),
                    detail: format!(
                        "not a TFRecord file: the length CRC of record 0 does not match \
                         (stored {stored:#010x}, computed {computed:#010x})"
                    ),
                });
            }
            return Err(Error::CorruptRecord {
                file: self.file.clone(),
                record: self.record,
                which: CrcKind::Length,
                stored,
                computed,
            });
        }
        Ok(Some(u64::from_le_bytes(len_bytes)))
    }

    /// Reads the next record's payload into `buf` (cleared first), checking
    /// both CRCs. Returns `Ok(false)` at the end of the file.
    pub fn read_record(&mut self, buf: &mut Vec<u8>) -> Result<bool> {
        if self.failed {
            return Ok(false);
        }
        let out = self.read_record_inner(buf);
        self.failed = out.is_err();
        out
    }

    fn read_record_inner(&mut self, buf: &mut Vec<u8>) -> Result<bool> {
        let Some(len) = self.read_header()? else {
            return Ok(false);
        };
        buf.clear();
        // Grow as bytes arrive rather than trusting `len` for the allocation.
        buf.reserve(len.min(1 << 26) as usize);
        let n = (&mut self.inner)
            .take(len)
            .read_to_end(buf)
            .map_err(|e| self.stream_error(e, "payload"))?;
        if (n as u64) < len {
            return Err(self.truncated(format!("payload: {n} of {len} bytes present")));
        }
        let mut crc = [0u8; 4];
        self.read_exact_or_truncated(&mut crc, "payload CRC")?;
        let stored = u32::from_le_bytes(crc);
        let computed = masked_crc32c(buf);
        if stored != computed {
            return Err(Error::CorruptRecord {
                file: self.file.clone(),
                record: self.record,
                which: CrcKind::Payload,
                stored,
                computed,
            });
        }
        self.record += 1;
        Ok(true)
    }

    /// Skips the next record without reading its payload into memory (its
    /// length CRC is checked, its payload CRC is not). Returns `Ok(false)`
    /// at the end of the file.
    pub fn skip_record(&mut self) -> Result<bool> {
        if self.failed {
            return Ok(false);
        }
        let out = self.skip_record_inner();
        self.failed = out.is_err();
        out
    }

    fn skip_record_inner(&mut self) -> Result<bool> {
        let Some(len) = self.read_header()? else {
            return Ok(false);
        };
        let skip = len + 4;
        let n = io::copy(&mut (&mut self.inner).take(skip), &mut io::sink())
            .map_err(|e| self.stream_error(e, "payload"))?;
        if n < skip {
            return Err(self.truncated(format!("payload and CRC: {n} of {skip} bytes present")));
        }
        self.record += 1;
        Ok(true)
    }
}

/// Writes records in TFRecord framing.
pub struct TfRecordWriter<W: Write> {
    inner: W,
}

impl TfRecordWriter<BufWriter<File>> {
    /// Creates (or truncates) an uncompressed TFRecord file.
    pub fn create(path: &Path) -> Result<Self> {
        let f = File::create(path).map_err(|e| Error::io(path, e))?;
        Ok(Self::new(BufWriter::new(f)))
    }
}

impl<W: Write> TfRecordWriter<W> {
    /// Wraps a byte sink (wrap it in a `flate2::write::GzEncoder` for gzip).
    pub fn new(inner: W) -> Self {
        Self { inner }
    }

    /// Appends one record.
    pub fn write_record(&mut self, payload: &[u8]) -> io::Result<()> {
        let len = (payload.len() as u64).to_le_bytes();
        self.inner.write_all(&len)?;
        self.inner.write_all(&masked_crc32c(&len).to_le_bytes())?;
        self.inner.write_all(payload)?;
        self.inner.write_all(&masked_crc32c(payload).to_le_bytes())
    }

    /// Flushes and returns the sink.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.inner.flush()?;
        Ok(self.inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_crc_of_empty_input_matches_tensorflow() {
        // crc32c("") = 0, so the masked value is the mask delta itself.
        assert_eq!(masked_crc32c(b""), MASK_DELTA);
    }

    #[test]
    fn records_round_trip_and_skip() {
        let mut w = TfRecordWriter::new(Vec::new());
        for p in [&b"alpha"[..], b"", b"gamma-gamma"] {
            w.write_record(p).unwrap();
        }
        let bytes = w.into_inner().unwrap();
        let mut r = TfRecordReader::new(&bytes[..], "mem");
        let mut buf = Vec::new();
        assert!(r.skip_record().unwrap());
        assert!(r.read_record(&mut buf).unwrap());
        assert_eq!(buf, b"");
        assert!(r.read_record(&mut buf).unwrap());
        assert_eq!(buf, b"gamma-gamma");
        assert!(!r.read_record(&mut buf).unwrap());
        assert_eq!(r.position(), 3);
    }
}
