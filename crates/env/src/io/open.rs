//! Opening scenario files of any supported format as a stream of scenarios.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::gpudrive::{JsonFlavor, parse_json_scenario, parse_json_scenario_sniffed};
use super::record_index::{IndexLocation, RecordIndex, is_gzip};
use super::tfrecord::TfRecordReader;
use super::womd::decode_scenario;
use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// A scenario file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// WOMD `Scenario` protos in TFRecord framing, uncompressed or gzip.
    Womd,
    /// GPUDrive JSON, one scenario per file.
    GpuDrive,
    /// Nocturne JSON (degrees, 2-D), one scenario per file. Never inferred
    /// from a name; an inferred `.json` file's flavour is told by its objects.
    Nocturne,
}

impl Format {
    /// The formats' names (each also accepted by [`Format::from_name`]).
    pub const NAMES: [&'static str; 3] = ["womd", "gpudrive", "nocturne"];

    /// Parses a format name: `womd` (or `tfrecord`), `gpudrive` (or `json`), `nocturne`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "womd" | "tfrecord" => Some(Format::Womd),
            "gpudrive" | "json" => Some(Format::GpuDrive),
            "nocturne" => Some(Format::Nocturne),
            _ => None,
        }
    }

    /// Infers the format from a file name: a name containing `.tfrecord`
    /// (`x.tfrecord`, `x.tfrecord.gz`, WOMD's `training.tfrecord-00000-of-01000`)
    /// is [`Format::Womd`]; `.json` is [`Format::GpuDrive`] (a reader of an
    /// inferred `.json` file tells Nocturne's flavour by its objects,
    /// [`JsonFlavor::sniff`]).
    pub fn infer(path: &Path) -> Result<Self> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if name.contains(".tfrecord") {
            Ok(Format::Womd)
        } else if name.ends_with(".json") {
            Ok(Format::GpuDrive)
        } else {
            Err(Error::Format {
                file: path.display().to_string(),
                detail: "cannot infer the format from the file name (expected *.tfrecord*, \
                         *.json); pass the format explicitly: womd, gpudrive or nocturne"
                    .into(),
            })
        }
    }
}

enum Source {
    Womd {
        reader: TfRecordReader<Box<dyn Read + Send>>,
        buf: Vec<u8>,
    },
    Json {
        path: PathBuf,
        /// `None`: told by the document's objects.
        flavor: Option<JsonFlavor>,
        done: bool,
    },
}

/// A stream of the scenarios in one file, read one at a time.
pub struct ScenarioReader {
    source: Source,
}

impl ScenarioReader {
    /// Opens `path`; `format` `None` infers it from the file name.
    pub fn open(path: impl AsRef<Path>, format: Option<Format>) -> Result<Self> {
        let path = path.as_ref();
        let sniff = format.is_none();
        let format = match format {
            Some(f) => f,
            None => Format::infer(path)?,
        };
        let source = match format {
            Format::Womd => Source::Womd {
                reader: TfRecordReader::open(path)?,
                buf: Vec::new(),
            },
            Format::GpuDrive | Format::Nocturne => {
                std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
                Source::Json {
                    path: path.to_path_buf(),
                    flavor: match format {
                        _ if sniff => None,
                        Format::Nocturne => Some(JsonFlavor::Nocturne),
                        _ => Some(JsonFlavor::GpuDrive),
                    },
                    done: false,
                }
            }
        };
        Ok(Self { source })
    }

    /// Index of the next scenario to be read.
    pub fn position(&self) -> usize {
        match &self.source {
            Source::Womd { reader, .. } => reader.position(),
            Source::Json { done, .. } => usize::from(*done),
        }
    }

    /// Skips the next scenario without decoding it; `Ok(false)` at the end.
    pub fn skip_one(&mut self) -> Result<bool> {
        match &mut self.source {
            Source::Womd { reader, .. } => reader.skip_record(),
            Source::Json { done, .. } => Ok(!std::mem::replace(done, true)),
        }
    }
}

impl Iterator for ScenarioReader {
    type Item = Result<Scenario>;

    fn next(&mut self) -> Option<Result<Scenario>> {
        match &mut self.source {
            Source::Womd { reader, buf } => {
                let record = reader.position();
                match reader.read_record(buf) {
                    Ok(true) => Some(decode_scenario(buf, reader.file(), record)),
                    Ok(false) => None,
                    Err(e) => Some(Err(e)),
                }
            }
            Source::Json { path, flavor, done } => {
                if std::mem::replace(done, true) {
                    return None;
                }
                let file = path.display().to_string();
                Some(
                    std::fs::read(&*path)
                        .map_err(|e| Error::io(&*path, e))
                        .and_then(|bytes| json_text(bytes, &file))
                        .and_then(|text| match flavor {
                            Some(f) => parse_json_scenario(&text, &file, *f),
                            None => parse_json_scenario_sniffed(&text, &file),
                        }),
                )
            }
        }
    }
}

/// The text of a JSON file: compressed or non-UTF-8 bytes are a
/// [`Error::Format`] naming the byte offset.
fn json_text(bytes: Vec<u8>, file: &str) -> Result<String> {
    let format = |detail: String| Error::Format {
        file: file.to_string(),
        detail,
    };
    for (magic, what) in [
        (&[0x1f, 0x8b][..], "gzip"),
        (&[0x28, 0xb5, 0x2f, 0xfd][..], "zstd"),
        (&[0x42, 0x5a, 0x68][..], "bzip2"),
        (&[0xfd, 0x37, 0x7a, 0x58, 0x5a][..], "xz"),
        (&[0x50, 0x4b, 0x03, 0x04][..], "zip"),
    ] {
        if bytes.starts_with(magic) {
            return Err(format(format!(
                "{what}-compressed bytes at byte 0: JSON scenarios must be decompressed first"
            )));
        }
    }
    String::from_utf8(bytes).map_err(|e| {
        format(format!(
            "invalid UTF-8 at byte {}: JSON text must be UTF-8",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Loads the scenario at `index` (0-based) of a file. In an uncompressed
/// TFRecord shard, a record past the first is read at its offset through
/// the shard's record index ([`RecordIndex`], built from the record headers
/// and cached beside the shard on first use); otherwise the records before
/// it are skipped without decoding them.
pub fn load_scenario(
    path: impl AsRef<Path>,
    format: Option<Format>,
    index: usize,
) -> Result<Scenario> {
    let path = path.as_ref();
    let womd = match format {
        Some(f) => f == Format::Womd,
        None => Format::infer(path)? == Format::Womd,
    };
    if womd && index > 0 && !is_gzip(path)? {
        return RecordIndex::open(path, &IndexLocation::default())?.decode(path, index);
    }
    let mut reader = ScenarioReader::open(path, format)?;
    for skipped in 0..index {
        if !reader.skip_one()? {
            return Err(Error::IndexOutOfRange {
                file: path.display().to_string(),
                index,
                available: skipped,
            });
        }
    }
    match reader.next() {
        Some(s) => s,
        None => Err(Error::IndexOutOfRange {
            file: path.display().to_string(),
            index,
            available: index,
        }),
    }
}
