//! Writing scenarios as WOMD TFRecord files.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::tfrecord::TfRecordWriter;
use super::womd::encode_scenario;
use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// Writes `scenarios` to `path` as WOMD `Scenario` protos in TFRecord framing
/// (global coordinates restored from each scenario's origin), gzip-compressed
/// as a whole when `gzip`. Returns the number of records written.
pub fn write_scenarios<'a>(
    path: &Path,
    scenarios: impl IntoIterator<Item = &'a Scenario>,
    gzip: bool,
) -> Result<usize> {
    let io = |e| Error::io(path, e);
    let file = BufWriter::new(File::create(path).map_err(io)?);
    fn write_all<'a, W: Write>(
        w: W,
        scenarios: impl IntoIterator<Item = &'a Scenario>,
    ) -> std::io::Result<(W, usize)> {
        let mut w = TfRecordWriter::new(w);
        let mut n = 0;
        for s in scenarios {
            w.write_record(&encode_scenario(s))?;
            n += 1;
        }
        Ok((w.into_inner()?, n))
    }
    if gzip {
        let gz = flate2::write::GzEncoder::new(file, flate2::Compression::default());
        let (gz, n) = write_all(gz, scenarios).map_err(io)?;
        gz.finish().map_err(io)?.flush().map_err(io)?;
        Ok(n)
    } else {
        let (mut f, n) = write_all(file, scenarios).map_err(io)?;
        f.flush().map_err(io)?;
        Ok(n)
    }
}
