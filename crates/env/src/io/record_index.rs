//! The lazy index of one scenario shard: where each record starts, built
//! once by reading only the record headers and cached in a small file
//! beside the shard (or in a cache directory), so that reopening a dataset
//! reads no scenario.
//!
//! An index file is `b"MDGSIDX1" | u64 shard size | i64 shard mtime (ns) |
//! u8 kind | u64 records | u64 stop | records x (u64 offset, u64 length) |
//! u32 masked CRC-32C of all the bytes before it`, little-endian. It is
//! trusted only when its magic, CRC, kind, size and modification time all
//! match the shard as it is now; otherwise the shard is indexed again and
//! the file rewritten.

use std::fs::File;
use std::io::{BufReader, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

use super::tfrecord::{GZIP_MAGIC, TfRecordReader, masked_crc32c, read_full};
use super::womd::decode_scenario;
use crate::error::{Error, Result};
use crate::scenario::Scenario;

const MAGIC: &[u8; 8] = b"MDGSIDX1";
/// The smallest TFRecord record (an empty payload): 8 + 4 + 4 bytes.
const MIN_RECORD: u64 = 16;
const HEADER: usize = 8 + 8 + 8 + 1 + 8 + 8;

/// How a shard's records are reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardKind {
    /// Uncompressed TFRecord: each record read at its byte offset.
    TfRecord,
    /// Gzip-compressed TFRecord: no random access; records are read in
    /// order from the stream (offsets are into the decompressed bytes).
    GzipTfRecord,
}

impl ShardKind {
    fn code(self) -> u8 {
        match self {
            ShardKind::TfRecord => 1,
            ShardKind::GzipTfRecord => 2,
        }
    }
}

/// The records of one TFRecord shard.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordIndex {
    /// How the records are reached.
    pub kind: ShardKind,
    /// Byte offset of each record's header, `[records]`.
    pub offsets: Vec<u64>,
    /// Payload length of each record in bytes, `[records]`.
    pub lengths: Vec<u64>,
    /// `Some(offset)`: indexing stopped at a record whose framing is broken
    /// (a length CRC mismatch or a truncated record) starting at this byte
    /// offset; that record is reported, with its file and index, when a
    /// reader reaches it ([`RecordIndex::records`] counts it).
    pub broken_at: Option<u64>,
    size: u64,
    mtime_ns: i64,
}

/// Where an index is looked for and written.
#[derive(Clone, Debug, Default)]
pub struct IndexLocation {
    /// Write index files here (named for the shard's absolute path) rather
    /// than beside the shards; `None`: beside the shard, or the user cache
    /// directory ([`default_cache_dir`]) where the shard's directory is not
    /// writable.
    pub cache_dir: Option<PathBuf>,
}

/// `$MDGSIM_CACHE_DIR`, else `$XDG_CACHE_HOME/mdgsim`, else
/// `$HOME/.cache/mdgsim`, else the system temporary directory's `mdgsim`.
pub fn default_cache_dir() -> PathBuf {
    let var = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    var("MDGSIM_CACHE_DIR")
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("mdgsim")))
        .or_else(|| var("HOME").map(|d| d.join(".cache").join("mdgsim")))
        .unwrap_or_else(|| std::env::temp_dir().join("mdgsim"))
}

fn stamp(path: &Path) -> Result<(u64, i64)> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let mtime_ns = meta
        .modified()
        .ok()
        .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos().min(i64::MAX as u128) as i64);
    Ok((meta.len(), mtime_ns))
}

impl RecordIndex {
    /// Records a reader can reach: the indexed ones, plus the broken one.
    pub fn records(&self) -> usize {
        self.offsets.len() + usize::from(self.broken_at.is_some())
    }

    /// The index of `shard`: read from its index file when that file
    /// matches the shard as it is now, built from the record headers (and
    /// written, best effort) otherwise. A shard that is not TFRecord at all
    /// (record 0 unreadable) is an error here.
    pub fn open(shard: &Path, location: &IndexLocation) -> Result<Self> {
        let (size, mtime_ns) = stamp(shard)?;
        let candidates = index_paths(shard, location);
        for p in &candidates {
            if let Some(index) = Self::read_file(p, size, mtime_ns) {
                return Ok(index);
            }
        }
        let index = Self::build(shard, size, mtime_ns)?;
        // Best effort: a dataset on a read-only disk with no writable
        // cache directory is indexed again at each open. A directory whose
        // mode grants no one write access is left alone even where the
        // process could write (as root can).
        for p in &candidates {
            if p.parent().is_some_and(read_only_dir) {
                continue;
            }
            if index.write_file(p).is_ok() {
                break;
            }
        }
        Ok(index)
    }

    /// Indexes `shard` by reading its record headers (and, for gzip, the
    /// decompressed stream); payloads are not read from an uncompressed shard.
    pub fn build(shard: &Path, size: u64, mtime_ns: i64) -> Result<Self> {
        let mut index = Self {
            kind: ShardKind::TfRecord,
            offsets: Vec::new(),
            lengths: Vec::new(),
            broken_at: None,
            size,
            mtime_ns,
        };
        if is_gzip(shard)? {
            index.kind = ShardKind::GzipTfRecord;
            index.build_gzip(shard)?;
        } else {
            let file = File::open(shard).map_err(|e| Error::io(shard, e))?;
            index.build_plain(shard, BufReader::with_capacity(1 << 12, file))?;
        }
        Ok(index)
    }

    fn build_plain(&mut self, shard: &Path, mut r: BufReader<File>) -> Result<()> {
        let mut offset = 0u64;
        loop {
            let mut header = [0u8; 12];
            let n = read_full(&mut r, &mut header).map_err(|e| Error::io(shard, e))?;
            if n == 0 {
                return Ok(());
            }
            let len = u64::from_le_bytes(header[..8].try_into().expect("8 bytes"));
            let crc = u32::from_le_bytes(header[8..].try_into().expect("4 bytes"));
            let intact = n == 12 && crc == masked_crc32c(&header[..8]);
            let end = offset
                .checked_add(len)
                .and_then(|e| e.checked_add(MIN_RECORD));
            if !intact || end.is_none_or(|e| e > self.size) {
                return self.stop_at(shard, offset);
            }
            self.offsets.push(offset);
            self.lengths.push(len);
            let next = end.expect("checked");
            r.seek_relative((next - offset - 12) as i64)
                .map_err(|e| Error::io(shard, e))?;
            offset = next;
        }
    }

    fn build_gzip(&mut self, shard: &Path) -> Result<()> {
        let mut reader = TfRecordReader::open(shard)?;
        let mut offset = 0u64;
        let mut buf = Vec::new();
        loop {
            match reader.read_record(&mut buf) {
                Ok(true) => {
                    self.offsets.push(offset);
                    self.lengths.push(buf.len() as u64);
                    offset += buf.len() as u64 + MIN_RECORD;
                }
                Ok(false) => return Ok(()),
                Err(e) if self.offsets.is_empty() => return Err(e),
                Err(_) => {
                    self.broken_at = Some(offset);
                    return Ok(());
                }
            }
        }
    }

    /// Indexing stops at the record at `offset`: on record 0 the shard is
    /// not TFRecord (or is empty of intact records) and that is an error now;
    /// later it is reported when reached.
    fn stop_at(&mut self, shard: &Path, offset: u64) -> Result<()> {
        if self.offsets.is_empty() {
            let mut file = File::open(shard).map_err(|e| Error::io(shard, e))?;
            file.seek(SeekFrom::Start(offset))
                .map_err(|e| Error::io(shard, e))?;
            let mut reader = TfRecordReader::new(BufReader::new(file), shard.display().to_string());
            reader.read_record(&mut Vec::new())?;
            return Err(Error::Format {
                file: shard.display().to_string(),
                detail: "record 0: broken TFRecord framing".into(),
            });
        }
        self.broken_at = Some(offset);
        Ok(())
    }

    /// Decodes record `record` of the uncompressed shard at `shard`, read
    /// at its offset (both CRCs checked). `record` may be the broken one
    /// (`== offsets.len()` with [`RecordIndex::broken_at`] set): its error
    /// is returned.
    pub fn decode(&self, shard: &Path, record: usize) -> Result<Scenario> {
        let mut buf = Vec::new();
        let record = self.read_payload(shard, record, &mut buf)?;
        decode_scenario(&buf, &shard.display().to_string(), record)
    }

    /// Reads the payload of record `record` of the uncompressed shard at
    /// `shard` into `buf` (both CRCs checked) and returns the record's
    /// index; errors as [`RecordIndex::decode`].
    pub fn read_payload(&self, shard: &Path, record: usize, buf: &mut Vec<u8>) -> Result<usize> {
        // Past the broken record, that record's error is what a reader meets.
        let (offset, record) = match (self.offsets.get(record), self.broken_at) {
            (Some(&o), _) => (o, record),
            (None, Some(o)) => (o, self.offsets.len()),
            _ => {
                return Err(Error::IndexOutOfRange {
                    file: shard.display().to_string(),
                    index: record,
                    available: self.records(),
                });
            }
        };
        let mut file = File::open(shard).map_err(|e| Error::io(shard, e))?;
        file.seek(SeekFrom::Start(offset))
            .map_err(|e| Error::io(shard, e))?;
        let name = shard.display().to_string();
        let mut reader = TfRecordReader::new(BufReader::new(file), name).counting_from(record);
        if !reader.read_record(buf)? {
            return Err(changed(shard, record, "the shard ends before it"));
        }
        if self.lengths.get(record) != Some(&(buf.len() as u64)) {
            return Err(changed(shard, record, "its length differs from the index"));
        }
        Ok(record)
    }

    fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER + 16 * self.offsets.len() + 4);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&self.size.to_le_bytes());
        out.extend_from_slice(&self.mtime_ns.to_le_bytes());
        out.push(self.kind.code());
        out.extend_from_slice(&(self.offsets.len() as u64).to_le_bytes());
        out.extend_from_slice(&self.broken_at.map_or(u64::MAX, |o| o).to_le_bytes());
        for (o, l) in self.offsets.iter().zip(&self.lengths) {
            out.extend_from_slice(&o.to_le_bytes());
            out.extend_from_slice(&l.to_le_bytes());
        }
        let crc = masked_crc32c(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// The index stored at `path`, if it is intact and describes a shard of
    /// this `size` and `mtime_ns`.
    fn read_file(path: &Path, size: u64, mtime_ns: i64) -> Option<Self> {
        let meta = std::fs::metadata(path).ok()?;
        // A shard of `size` bytes holds at most size / 16 records.
        if meta.len() > HEADER as u64 + 16 * (size / MIN_RECORD) + 4 {
            return None;
        }
        let bytes = std::fs::read(path).ok()?;
        if bytes.len() < HEADER + 4 || &bytes[..8] != MAGIC {
            return None;
        }
        let (body, crc) = bytes.split_at(bytes.len() - 4);
        if masked_crc32c(body) != u32::from_le_bytes(crc.try_into().ok()?) {
            return None;
        }
        let u64_at = |k: usize| u64::from_le_bytes(body[k..k + 8].try_into().expect("8 bytes"));
        let kind = match body[24] {
            1 => ShardKind::TfRecord,
            2 => ShardKind::GzipTfRecord,
            _ => return None,
        };
        let records = u64_at(25);
        let broken = u64_at(33);
        if u64_at(8) != size
            || u64_at(16) as i64 != mtime_ns
            || records.checked_mul(16)? != (body.len() - HEADER) as u64
        {
            return None;
        }
        let (mut offsets, mut lengths) = (Vec::new(), Vec::new());
        for k in 0..records as usize {
            offsets.push(u64_at(HEADER + 16 * k));
            lengths.push(u64_at(HEADER + 16 * k + 8));
        }
        Some(Self {
            kind,
            offsets,
            lengths,
            broken_at: (broken != u64::MAX).then_some(broken),
            size,
            mtime_ns,
        })
    }

    /// Writes the index to `path` atomically (a temporary file renamed).
    fn write_file(&self, path: &Path) -> std::io::Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let tmp = path.with_extension(format!("tmp{}", std::process::id()));
        std::fs::write(&tmp, self.encode())?;
        std::fs::rename(&tmp, path).inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
    }
}

/// Where the index of `shard` may be: the cache directory when one is
/// given; else beside the shard (a hidden `.NAME.mdgidx`, which globs of
/// the shards do not match), then the user cache directory.
pub fn index_paths(shard: &Path, location: &IndexLocation) -> Vec<PathBuf> {
    let name = shard
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let absolute = std::path::absolute(shard).unwrap_or_else(|_| shard.to_path_buf());
    let key = format!(
        "{:08x}-{name}.mdgidx",
        crc32c::crc32c(absolute.to_string_lossy().as_bytes())
    );
    match &location.cache_dir {
        Some(dir) => vec![dir.join(key)],
        None => {
            let beside = shard.with_file_name(format!(".{name}.mdgidx"));
            vec![beside, default_cache_dir().join("index").join(key)]
        }
    }
}

/// Whether `dir` exists and its mode grants no one write access.
fn read_only_dir(dir: &Path) -> bool {
    std::fs::metadata(dir).is_ok_and(|m| m.permissions().readonly())
}

/// Whether the file at `path` starts with the gzip magic bytes.
pub fn is_gzip(path: &Path) -> Result<bool> {
    let mut head = [0u8; 2];
    let mut f = File::open(path).map_err(|e| Error::io(path, e))?;
    let n = read_full(&mut f, &mut head).map_err(|e| Error::io(path, e))?;
    Ok(n == 2 && head == GZIP_MAGIC)
}

/// The error for a record that no longer matches its shard's index.
pub(crate) fn changed(shard: &Path, record: usize, what: &str) -> Error {
    Error::Format {
        file: shard.display().to_string(),
        detail: format!(
            "record {record}: {what}: the shard changed since it was indexed; open it again"
        ),
    }
}
