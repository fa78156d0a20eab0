//! The curves of a training run as PNGs, drawn with `plotters` (text in
//! DejaVu Sans, compiled in, so a plot needs no system font):
//!
//! - [`write_loss_curve`], `loss.png`: losses against optimiser step on a
//!   log-scale y axis, the raw total faint and moving averages over it
//!   (total black, `L_d` blue, `L_p` orange);
//! - [`write_learning_curve`], `eval.png`: the held-out open-loop scores
//!   against step, CR and OR (%) above, SADE and minSADE (m) below.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::{Error, Result};

pub(crate) const SIZE: (u32, u32) = (900, 540);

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

/// One row of the learning curve (`eval.csv`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvalPoint {
    /// Optimiser step.
    pub step: usize,
    /// Collision rate (0..1).
    pub collision_rate: f64,
    /// Off-road rate (0..1).
    pub offroad_rate: f64,
    /// SADE (m).
    pub sade: f64,
    /// minSADE (m).
    pub min_sade: f64,
}

/// One panel of the learning curve: its area, title, top of the y axis and
/// two series (name, colour, value of a point).
type Panel<'a, 'b> = (
    &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    &'static str,
    f64,
    [(&'static str, RGBColor, fn(&EvalPoint) -> f64); 2],
);

/// Registers the compiled-in font as plotters' "sans-serif" (once).
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font; registration only parses them.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

pub(crate) fn plot_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Config(format!("drawing {}: {e}", path.display()))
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

/// Draws into an RGB buffer of [`SIZE`] and writes it as a PNG.
pub(crate) fn render(
    path: &Path,
    draw: impl FnOnce(
        DrawingArea<BitMapBackend, plotters::coord::Shift>,
    ) -> std::result::Result<(), String>,
) -> Result<()> {
    register_font();
    let (w, h) = SIZE;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
        draw(root.clone()).map_err(|e| plot_error(path, e))?;
        root.present().map_err(|e| plot_error(path, e))?;
    }
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| plot_error(path, e))?;
    writer
        .write_image_data(&rgb)
        .map_err(|e| plot_error(path, e))?;
    writer.finish().map_err(|e| plot_error(path, e))?;
    Ok(())
}

/// Writes `loss.png` of `points` (at least two).
pub fn write_loss_curve(path: &Path, points: &[LossPoint]) -> Result<()> {
    if points.len() < 2 {
        return Err(Error::Config(format!(
            "a loss curve needs at least two points, got {}",
            points.len()
        )));
    }
    let col = |f: fn(&LossPoint) -> f32| -> Vec<f64> {
        points.iter().map(|p| (f(p) as f64).max(1e-6)).collect()
    };
    let (total, den, pred) = (col(|p| p.total), col(|p| p.denoise), col(|p| p.predict));
    let steps: Vec<f64> = points.iter().map(|p| p.step as f64).collect();
    let window = (points.len() / 50).max(1);
    let finite = total
        .iter()
        .chain(&den)
        .chain(&pred)
        .filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, 0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let (lo, hi) = (lo * 0.8, hi * 1.25);
    let (x0, x1) = (steps[0], steps[steps.len() - 1].max(steps[0] + 1.0));
    render(path, |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption("training loss", ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, (lo..hi).log_scale())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("optimiser step")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc("loss (log scale)")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        let series = |v: &[f64]| -> Vec<(f64, f64)> {
            steps.iter().copied().zip(v.iter().copied()).collect()
        };
        chart
            .draw_series(LineSeries::new(series(&total), RGBColor(200, 200, 200)))
            .map_err(|e| e.to_string())?;
        for (v, colour, name) in [
            (&den, RGBColor(31, 119, 180), "L_d (moving average)"),
            (&pred, RGBColor(255, 127, 14), "L_p (moving average)"),
            (&total, BLACK, "L_d + lambda L_p (moving average)"),
        ] {
            chart
                .draw_series(LineSeries::new(
                    series(&smooth(v, window)),
                    colour.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())
    })
}

/// Writes `eval.png` of the learning curve `points` (at least one).
pub fn write_learning_curve(path: &Path, points: &[EvalPoint]) -> Result<()> {
    if points.is_empty() {
        return Err(Error::Config(
            "a learning curve needs at least one point".into(),
        ));
    }
    let x0 = points[0].step as f64;
    let x1 = (points[points.len() - 1].step as f64).max(x0 + 1.0);
    let pct_max = points
        .iter()
        .map(|p| 100.0 * p.collision_rate.max(p.offroad_rate))
        .fold(1.0f64, f64::max)
        * 1.1;
    let m_max = points
        .iter()
        .map(|p| p.sade.max(p.min_sade))
        .fold(0.1f64, f64::max)
        * 1.1;
    render(path, |root| {
        let (top, bottom) = root.split_vertically(SIZE.1 / 2);
        let panels: [Panel<'_, '_>; 2] = [
            (
                &top,
                "held-out one-step CR and OR (%)",
                pct_max,
                [
                    ("CR", RGBColor(214, 39, 40), |p| 100.0 * p.collision_rate),
                    ("OR", RGBColor(44, 160, 44), |p| 100.0 * p.offroad_rate),
                ],
            ),
            (
                &bottom,
                "held-out SADE and minSADE (m)",
                m_max,
                [
                    ("SADE", RGBColor(148, 103, 189), |p| p.sade),
                    ("minSADE", RGBColor(31, 119, 180), |p| p.min_sade),
                ],
            ),
        ];
        for (area, title, y_max, series) in panels {
            let mut chart = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(34)
                .y_label_area_size(54)
                .build_cartesian_2d(x0..x1, 0f64..y_max)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("optimiser step")
                .x_label_formatter(&|x| format!("{x:.0}"))
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|e| e.to_string())?;
            for (name, colour, f) in series {
                let line: Vec<(f64, f64)> = points.iter().map(|p| (p.step as f64, f(p))).collect();
                chart
                    .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
                    .map_err(|e| e.to_string())?
                    .label(name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                chart
                    .draw_series(line.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
                    .map_err(|e| e.to_string())?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_curves_are_pngs_with_ink() {
        let dir = tempfile::tempdir().unwrap();
        let loss: Vec<LossPoint> = (1..=300)
            .map(|s| LossPoint {
                step: s,
                total: 30.0 / (s as f32).sqrt(),
                denoise: 20.0 / (s as f32).sqrt(),
                predict: 2.0,
            })
            .collect();
        let a = dir.path().join("loss.png");
        write_loss_curve(&a, &loss).unwrap();
        let evals: Vec<EvalPoint> = (1..=5)
            .map(|k| EvalPoint {
                step: 250 * k,
                collision_rate: 0.2 / k as f64,
                offroad_rate: 0.3 / k as f64,
                sade: 3.0 - 0.2 * k as f64,
                min_sade: 2.8 - 0.2 * k as f64,
            })
            .collect();
        let b = dir.path().join("eval.png");
        write_learning_curve(&b, &evals).unwrap();
        for f in [a, b] {
            let bytes = std::fs::read(&f).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
            let dec = png::Decoder::new(std::io::Cursor::new(bytes));
            let mut reader = dec.read_info().unwrap();
            let mut buf = vec![0; reader.output_buffer_size().unwrap()];
            reader.next_frame(&mut buf).unwrap();
            let dark = buf.chunks(3).filter(|p| p.iter().all(|&c| c < 80)).count();
            assert!(
                dark > 2000,
                "{}: {dark} dark pixels (axes, labels, curves)",
                f.display()
            );
        }
        assert!(write_loss_curve(&dir.path().join("x.png"), &loss[..1]).is_err());
        assert!(write_learning_curve(&dir.path().join("y.png"), &[]).is_err());
    }
}
