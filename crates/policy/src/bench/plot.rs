//! The plots of a benchmark run, drawn with `plotters` like the training
//! plots (same font and PNG writer):
//!
//! - `cls.png`: mean CLS per planner, one bar per background (log is
//!   CLS-NR, IDM and MDG CLS-R side by side), with the 95 % CI;
//! - `components.png`: each CLS component per planner, one panel per background;
//! - `cls_hist.png`: the per-scenario CLS, ten bins, per planner, one panel
//!   per background.

use std::path::Path;

use plotters::prelude::*;

use super::results::Summary;
use super::runner::ScenarioRow;
use crate::error::Result;
use crate::train::plot::render;

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// One named series of bar heights (and optional error half widths).
type Series = (String, Vec<f64>, Vec<f64>);

/// Grouped bars: `groups` along x, one bar per series in each; the x axis
/// runs `legend_room` groups past the last, where the legend sits.
fn grouped_bars(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    groups: &[String],
    series: &[Series],
    y_max: f64,
    legend_room: f64,
) -> std::result::Result<(), String> {
    let n = groups.len().max(1) as f64 + legend_room;
    let labels = groups.to_vec();
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 17))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(44)
        .build_cartesian_2d(-0.5f64..n - 0.5, 0f64..y_max)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(4 * (n.ceil() as usize + 1))
        .x_label_formatter(&|x| {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 {
                labels.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| e.to_string())?;
    let m = series.len().max(1) as f64;
    let width = 0.8 / m;
    for (k, (name, values, errors)) in series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let x0 = |g: usize| g as f64 - 0.4 + k as f64 * width;
        chart
            .draw_series(values.iter().enumerate().map(|(g, &v)| {
                Rectangle::new([(x0(g), 0.0), (x0(g) + width * 0.92, v)], colour.filled())
            }))
            .map_err(|e| e.to_string())?
            .label(name.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled()));
        chart
            .draw_series(
                errors
                    .iter()
                    .enumerate()
                    .filter(|(_, e)| **e > 0.0)
                    .map(|(g, &e)| {
                        let x = x0(g) + width * 0.46;
                        let v = values[g];
                        PathElement::new(vec![(x, v - e), (x, v + e)], BLACK.stroke_width(1))
                    }),
            )
            .map_err(|e| e.to_string())?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

fn unique<'a>(items: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for i in items {
        if !out.iter().any(|o| o == i) {
            out.push(i.to_string());
        }
    }
    out
}

/// The component means of a summary, with their names.
/// A component's label and how to read it from a summary.
type Component = (&'static str, fn(&Summary) -> f64);

const COMPONENTS: [Component; 8] = [
    ("no at-fault coll.", |s| s.no_at_fault_collisions),
    ("drivable", |s| s.drivable_area_compliance),
    ("direction", |s| s.driving_direction_compliance),
    ("making prog.", |s| s.ego_is_making_progress),
    ("progress", |s| s.ego_progress_along_expert_route),
    ("TTC", |s| s.time_to_collision_within_bound),
    ("speed limit", |s| s.speed_limit_compliance),
    ("comfort", |s| s.ego_is_comfortable),
];

/// Writes `cls.png`, `components.png` and `cls_hist.png` into `dir`.
pub fn write_plots(dir: &Path, summaries: &[Summary], rows: &[ScenarioRow]) -> Result<()> {
    let planners = unique(summaries.iter().map(|s| s.planner.as_str()));
    let backgrounds = unique(summaries.iter().map(|s| s.background.as_str()));
    let find = |p: &str, b: &str| {
        summaries
            .iter()
            .find(|s| s.planner == p && s.background == b)
    };
    let label = |b: &str| {
        if b == "log" {
            format!("{b} (CLS-NR)")
        } else {
            format!("{b} (CLS-R)")
        }
    };

    let series: Vec<Series> = backgrounds
        .iter()
        .map(|b| {
            let v = planners
                .iter()
                .map(|p| find(p, b).map_or(0.0, |s| s.cls))
                .collect();
            let e = planners
                .iter()
                .map(|p| find(p, b).map_or(0.0, |s| s.cls_ci95))
                .collect();
            (label(b), v, e)
        })
        .collect();
    render(&dir.join("cls.png"), |root| {
        grouped_bars(
            &root,
            "nuPlan CLS per planner (mean, 95 % CI)",
            &planners,
            &series,
            1.15,
            0.0,
        )
    })?;

    let names: Vec<String> = COMPONENTS.iter().map(|c| c.0.to_string()).collect();
    render(&dir.join("components.png"), |root| {
        let panels = root.split_evenly((backgrounds.len().max(1), 1));
        for (area, b) in panels.iter().zip(&backgrounds) {
            let series: Vec<Series> = planners
                .iter()
                .map(|p| {
                    let v = COMPONENTS
                        .iter()
                        .map(|c| find(p, b).map_or(0.0, |s| c.1(s)))
                        .collect();
                    (p.clone(), v, Vec::new())
                })
                .collect();
            grouped_bars(
                area,
                &format!("CLS components, {} background", b),
                &names,
                &series,
                1.1,
                1.7,
            )?;
        }
        Ok(())
    })?;

    let bins: Vec<String> = (0..10)
        .map(|k| format!("{:.1}-{:.1}", k as f64 / 10.0, (k + 1) as f64 / 10.0))
        .collect();
    render(&dir.join("cls_hist.png"), |root| {
        let panels = root.split_evenly((backgrounds.len().max(1), 1));
        for (area, b) in panels.iter().zip(&backgrounds) {
            let mut y_max = 0.0f64;
            let series: Vec<Series> = planners
                .iter()
                .map(|p| {
                    let mut h = vec![0.0; 10];
                    let mine: Vec<&ScenarioRow> = rows
                        .iter()
                        .filter(|r| &r.planner == p && &r.background == b)
                        .collect();
                    for r in &mine {
                        h[((r.cls * 10.0) as usize).min(9)] += 1.0;
                    }
                    let n = mine.len().max(1) as f64;
                    for v in &mut h {
                        *v /= n;
                        y_max = y_max.max(*v);
                    }
                    (p.clone(), h, Vec::new())
                })
                .collect();
            grouped_bars(
                area,
                &format!("per-scenario CLS (share per bin), {} background", b),
                &bins,
                &series,
                (y_max * 1.15).max(0.1),
                2.0,
            )?;
        }
        Ok(())
    })
}
