//! Drawing one simulator step.

use super::canvas::Canvas;
use super::palette::Colour;
use crate::error::{Error, Result};
use crate::geometry::box_corners;
use crate::scenario::SignalState;
use crate::sim::Simulator;

/// What the frame shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum View {
    /// Centred on the SDC (the scene's centre when it has none), this many
    /// metres from the centre to the nearer frame border.
    Sdc {
        /// Half the shorter side of the frame (m).
        radius_m: f32,
    },
    /// The whole map and every agent.
    Scene,
}

impl View {
    /// Names of the views.
    pub const NAMES: [&'static str; 2] = ["sdc", "scene"];

    /// The view `name` (`"sdc"` with `radius_m`, or `"scene"`).
    pub fn from_name(name: &str, radius_m: f32) -> crate::Result<Self> {
        match name {
            "sdc" => Ok(View::Sdc { radius_m }),
            "scene" => Ok(View::Scene),
            other => Err(crate::names::unknown("render view", other, &Self::NAMES)),
        }
    }
}

/// Frame size and view.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderConfig {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// What to show.
    pub view: View,
}

impl RenderConfig {
    /// The longest side of a frame (px).
    pub const MAX_SIDE: usize = 8192;
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            width: 400,
            height: 400,
            view: View::Sdc { radius_m: 50.0 },
        }
    }
}

/// Draws `sim`'s current step: crosswalks, lanes, road lines, road edges,
/// signals at their stop points, the SDC's route, then every valid agent as
/// its oriented box coloured by its controller (the SDC outlined).
pub fn render(sim: &Simulator, config: &RenderConfig) -> Result<Canvas> {
    let max = RenderConfig::MAX_SIDE;
    if config.width == 0 || config.height == 0 || config.width > max || config.height > max {
        return Err(Error::Config(format!(
            "frame size {}x{} must be between 1x1 and {max}x{max}",
            config.width, config.height
        )));
    }
    let s = sim.scenario();
    let states = sim.states();
    let sdc = s.sdc_track_index.filter(|&i| states[i].valid);
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    let mut grow = |x: f32, y: f32| {
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    };
    for l in &s.map.lanes {
        l.polyline.iter().for_each(|p| grow(p.x, p.y));
    }
    for e in &s.map.road_edges {
        e.polyline.iter().for_each(|p| grow(p.x, p.y));
    }
    for st in states.iter().filter(|st| st.valid) {
        grow(st.x, st.y);
    }
    if x0 > x1 {
        (x0, y0, x1, y1) = (-10.0, -10.0, 10.0, 10.0);
    }
    let short = config.width.min(config.height) as f32;
    let (centre, scale) = match config.view {
        View::Sdc { radius_m } => {
            if !(radius_m.is_finite() && radius_m > 0.0) {
                return Err(Error::Config(format!(
                    "view radius must be positive, got {radius_m}"
                )));
            }
            let c = sdc.map_or([0.5 * (x0 + x1), 0.5 * (y0 + y1)], |i| {
                [states[i].x, states[i].y]
            });
            (c, 0.5 * short / radius_m)
        }
        View::Scene => {
            let sx = config.width as f32 / (x1 - x0 + 10.0);
            let sy = config.height as f32 / (y1 - y0 + 10.0);
            ([0.5 * (x0 + x1), 0.5 * (y0 + y1)], sx.min(sy))
        }
    };
    let mut c = Canvas::new(config.width, config.height, centre, scale);
    let xy = |pts: &[crate::scenario::MapPoint]| -> Vec<[f32; 2]> {
        pts.iter().map(|p| [p.x, p.y]).collect()
    };
    for cw in &s.map.crosswalks {
        c.fill_polygon(&xy(&cw.polygon), Colour::Crosswalk);
    }
    for l in &s.map.lanes {
        c.polyline(&xy(&l.polyline), Colour::Lane);
    }
    for l in &s.map.road_lines {
        c.polyline(&xy(&l.polyline), Colour::RoadLine);
    }
    let edge_px = if scale >= 4.0 { 2 } else { 1 };
    for e in &s.map.road_edges {
        c.thick_polyline(&xy(&e.polyline), edge_px, Colour::RoadEdge);
    }
    if let Some(rows) = sim.map_index().signals.get(sim.t()) {
        let half = (0.8f32).max(1.5 / scale);
        for &(_, state, p) in rows {
            let colour = match state {
                SignalState::Stop | SignalState::ArrowStop | SignalState::FlashingStop => {
                    Colour::SignalStop
                }
                SignalState::Caution | SignalState::ArrowCaution | SignalState::FlashingCaution => {
                    Colour::SignalCaution
                }
                SignalState::Go | SignalState::ArrowGo => Colour::SignalGo,
                SignalState::Unknown => continue,
            };
            let sq = [
                [p[0] - half, p[1] - half],
                [p[0] + half, p[1] - half],
                [p[0] + half, p[1] + half],
                [p[0] - half, p[1] + half],
            ];
            c.fill_polygon(&sq, colour);
        }
    }
    if let Some(i) = sdc
        && let Some((path, s_now, _)) = sim.route_of(i)
    {
        let ahead: Vec<[f32; 2]> = (0..=60)
            .map(|k| {
                let p = path.at(s_now + k as f32 * 1.0, false);
                [p.x, p.y]
            })
            .collect();
        c.thick_polyline(&ahead, 2, Colour::Route);
    }
    let controllers = sim.controllers();
    for (i, st) in states.iter().enumerate() {
        if !st.valid {
            continue;
        }
        let corners = box_corners(st.x, st.y, st.heading, st.length, st.width);
        c.fill_polygon(&corners, Colour::of(controllers[i]));
        if Some(i) == sdc {
            let mut ring = corners.to_vec();
            ring.push(corners[0]);
            c.polyline(&ring, Colour::SdcOutline);
        }
    }
    Ok(c)
}
