//! GIF animations of rendered frames.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use super::canvas::Canvas;
use super::palette::PALETTE;
use crate::error::{Error, Result};

/// Writes `frames` (all the same size) to `path` as a looping GIF, each
/// frame shown for `delay_cs` hundredths of a second.
pub fn write_gif(path: &Path, frames: &[Canvas], delay_cs: u16) -> Result<()> {
    let io = |e: std::io::Error| Error::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let enc = |e: gif::EncodingError| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    };
    let first = frames
        .first()
        .ok_or_else(|| Error::Config("an animation needs at least one frame".into()))?;
    let (w, h) = (first.width(), first.height());
    if frames.iter().any(|f| f.width() != w || f.height() != h) {
        return Err(Error::Config(
            "every frame of an animation must have the same size".into(),
        ));
    }
    let (w16, h16) = (
        u16::try_from(w).map_err(|_| Error::Config(format!("GIF width {w} exceeds 65535")))?,
        u16::try_from(h).map_err(|_| Error::Config(format!("GIF height {h} exceeds 65535")))?,
    );
    let palette: Vec<u8> = PALETTE.iter().flatten().copied().collect();
    let file = BufWriter::new(File::create(path).map_err(io)?);
    let mut encoder = gif::Encoder::new(file, w16, h16, &palette).map_err(enc)?;
    encoder.set_repeat(gif::Repeat::Infinite).map_err(enc)?;
    for f in frames {
        let frame = gif::Frame {
            width: w16,
            height: h16,
            delay: delay_cs,
            buffer: std::borrow::Cow::Borrowed(f.indices()),
            ..Default::default()
        };
        encoder.write_frame(&frame).map_err(enc)?;
    }
    encoder.into_inner().map_err(enc)?;
    Ok(())
}
