//! The loss curve of a training run as a PNG: losses against optimiser
//! step on a log-scale y axis, raw values faint and a moving average
//! drawn over them, with numbered ticks on both axes.
//!
//! Colours: total loss grey (raw) and black (smoothed), `L_d` blue,
//! `L_p` orange (both smoothed).

use std::path::Path;

use crate::error::{Error, Result};

const W: usize = 800;
const H: usize = 480;
const LEFT: usize = 70;
const RIGHT: usize = 20;
const TOP: usize = 20;
const BOTTOM: usize = 40;

/// One row of the loss log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossPoint {
    /// Optimiser step.
    pub step: usize,
    /// `L_d + lambda L_p`.
    pub total: f32,
    /// `L_d`.
    pub denoise: f32,
    /// `L_p` (before the weight lambda).
    pub predict: f32,
}

struct Image {
    rgb: Vec<u8>,
}

impl Image {
    fn new() -> Self {
        Self {
            rgb: vec![255; W * H * 3],
        }
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < W && (y as usize) < H {
            let i = (y as usize * W + x as usize) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    fn line(&mut self, a: (f64, f64), b: (f64, f64), c: [u8; 3]) {
        let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let x = a.0 + (b.0 - a.0) * t;
            let y = a.1 + (b.1 - a.1) * t;
            self.put(x.round() as i64, y.round() as i64, c);
        }
    }

    /// Text in a 3x5 pixel font scaled by 2; `anchor_right` ends it at `x`.
    fn text(&mut self, s: &str, x: i64, y: i64, anchor_right: bool) {
        let width = s.chars().count() as i64 * 8;
        let mut cx = if anchor_right { x - width } else { x };
        for ch in s.chars() {
            let rows = glyph(ch);
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..3 {
                    if bits & (0b100 >> col) != 0 {
                        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                            self.put(cx + col * 2 + dx, y + r as i64 * 2 + dy, [0, 0, 0]);
                        }
                    }
                }
            }
            cx += 8;
        }
    }
}

/// Rows of a 3-pixel-wide glyph, top first (bit 2 is the left column).
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        'e' => [0, 7, 7, 4, 7],
        'k' => [4, 5, 6, 5, 5],
        _ => [0, 0, 0, 0, 0],
    }
}

/// Trailing moving average over `window` points.
fn smooth(v: &[f64], window: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    let mut sum = 0.0;
    for i in 0..v.len() {
        sum += v[i];
        if i >= window {
            sum -= v[i - window];
        }
        out.push(sum / (i + 1).min(window) as f64);
    }
    out
}

fn label(v: f64) -> String {
    if (0.01..10_000.0).contains(&v) {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{v:.0e}")
    }
}

/// Draws `points` (at least two, losses positive) to `path` as a PNG.
pub fn write_loss_curve(path: &Path, points: &[LossPoint]) -> Result<()> {
    if points.len() < 2 {
        return Err(Error::Config(format!(
            "a loss curve needs at least two points, got {}",
            points.len()
        )));
    }
    let series = |f: &dyn Fn(&LossPoint) -> f32| -> Vec<f64> {
        points
            .iter()
            .map(|p| (f(p) as f64).max(1e-6).log10())
            .collect()
    };
    let total = series(&|p| p.total);
    let den = series(&|p| p.denoise);
    let pred = series(&|p| p.predict);
    let window = (points.len() / 50).max(1);
    let lo = total
        .iter()
        .chain(&den)
        .chain(&pred)
        .copied()
        .fold(f64::INFINITY, f64::min)
        .floor();
    let hi = total
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil();
    let hi = if hi <= lo { lo + 1.0 } else { hi };
    let (s0, s1) = (points[0].step as f64, points[points.len() - 1].step as f64);
    let s1 = if s1 <= s0 { s0 + 1.0 } else { s1 };
    let px = |s: f64| LEFT as f64 + (s - s0) / (s1 - s0) * (W - LEFT - RIGHT) as f64;
    let py = |v: f64| TOP as f64 + (hi - v) / (hi - lo) * (H - TOP - BOTTOM) as f64;
    let mut img = Image::new();
    // Grid and ticks: decades and 2x, 5x on y; about 8 steps on x.
    let mut decade = lo;
    while decade <= hi + 1e-9 {
        for m in [1.0f64, 2.0, 5.0] {
            let v = decade + m.log10();
            if v > hi + 1e-9 {
                break;
            }
            let y = py(v);
            img.line((LEFT as f64, y), ((W - RIGHT) as f64, y), [225, 225, 225]);
            img.text(&label(10f64.powf(v)), LEFT as i64 - 6, y as i64 - 5, true);
        }
        decade += 1.0;
    }
    let raw = (s1 - s0) / 8.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * mag);
    let mut s = (s0 / step).ceil() * step;
    while s <= s1 + 1e-9 {
        let x = px(s);
        img.line((x, TOP as f64), (x, (H - BOTTOM) as f64), [225, 225, 225]);
        let text = if s >= 10_000.0 && (s / 1000.0).fract() == 0.0 {
            format!("{}k", (s / 1000.0) as u64)
        } else {
            format!("{}", s as u64)
        };
        img.text(
            &text,
            x as i64 - 4 * text.len() as i64,
            (H - BOTTOM) as i64 + 8,
            false,
        );
        s += step;
    }
    // Axes.
    let (x0, y0) = (LEFT as f64, (H - BOTTOM) as f64);
    img.line((x0, TOP as f64), (x0, y0), [0, 0, 0]);
    img.line((x0, y0), ((W - RIGHT) as f64, y0), [0, 0, 0]);
    let steps: Vec<f64> = points.iter().map(|p| p.step as f64).collect();
    let mut draw = |v: &[f64], c: [u8; 3]| {
        for k in 1..v.len() {
            img.line(
                (px(steps[k - 1]), py(v[k - 1])),
                (px(steps[k]), py(v[k])),
                c,
            );
        }
    };
    draw(&total, [200, 200, 200]);
    draw(&smooth(&den, window), [31, 119, 180]);
    draw(&smooth(&pred, window), [255, 127, 14]);
    draw(&smooth(&total, window), [0, 0, 0]);
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), W as u32, H as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| Error::io(path, e))?;
    writer
        .write_image_data(&img.rgb)
        .map_err(|e| Error::io(path, e))?;
    writer.finish().map_err(|e| Error::io(path, e))?;
    Ok(())
}
