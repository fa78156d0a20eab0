//! An indexed-colour raster (`[height][width]` palette indices, row 0 at
//! the top) with world-to-pixel mapping, lines and filled polygons.

use super::palette::{Colour, PALETTE};

/// A frame being drawn.
#[derive(Clone, Debug)]
pub struct Canvas {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
    /// World point at the frame's centre (m).
    centre: [f32; 2],
    /// Pixels per metre.
    scale: f32,
}

impl Canvas {
    /// A `width x height` frame showing the world around `centre` at
    /// `scale` pixels per metre, filled with the background.
    pub fn new(width: usize, height: usize, centre: [f32; 2], scale: f32) -> Self {
        Self {
            width,
            height,
            pixels: vec![Colour::Background as u8; width * height],
            centre,
            scale,
        }
    }

    /// Width (px).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height (px).
    pub fn height(&self) -> usize {
        self.height
    }

    /// Palette indices, `[height * width]`.
    pub fn indices(&self) -> &[u8] {
        &self.pixels
    }

    /// Pixel position of world point `(x, y)` (y up in the world, down in the frame).
    pub fn to_pixel(&self, x: f32, y: f32) -> [f32; 2] {
        [
            (x - self.centre[0]) * self.scale + 0.5 * self.width as f32,
            0.5 * self.height as f32 - (y - self.centre[1]) * self.scale,
        ]
    }

    /// Pixels per metre.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The colour at pixel `(column, row)`.
    pub fn get(&self, col: usize, row: usize) -> Colour {
        let k = self.pixels[row * self.width + col] as usize;
        ALL[k]
    }

    fn put(&mut self, col: i64, row: i64, c: Colour) {
        if col >= 0 && row >= 0 && (col as usize) < self.width && (row as usize) < self.height {
            self.pixels[row as usize * self.width + col as usize] = c as u8;
        }
    }

    /// A line between world points `a` and `b` drawn with a square brush
    /// of `2 r + 1` pixels.
    fn stroke(&mut self, a: [f32; 2], b: [f32; 2], r: i64, c: Colour) {
        let (p, q) = (self.to_pixel(a[0], a[1]), self.to_pixel(b[0], b[1]));
        let (m, w, h) = (r as f32, self.width as f32, self.height as f32);
        // Skip lines wholly outside the frame.
        if (p[0] < -m && q[0] < -m)
            || (p[1] < -m && q[1] < -m)
            || (p[0] >= w + m && q[0] >= w + m)
            || (p[1] >= h + m && q[1] >= h + m)
        {
            return;
        }
        // One step per pixel along the longer axis (at most 8192).
        let n = (q[0] - p[0])
            .abs()
            .max((q[1] - p[1]).abs())
            .ceil()
            .min(8192.0) as i64;
        for k in 0..=n {
            let t = if n == 0 { 0.0 } else { k as f32 / n as f32 };
            let x = (p[0] + t * (q[0] - p[0])).floor() as i64;
            let y = (p[1] + t * (q[1] - p[1])).floor() as i64;
            for dy in -r..=r {
                for dx in -r..=r {
                    self.put(x + dx, y + dy, c);
                }
            }
        }
    }

    /// A 1-pixel line between world points `a` and `b`.
    pub fn line(&mut self, a: [f32; 2], b: [f32; 2], c: Colour) {
        self.stroke(a, b, 0, c);
    }

    /// A polyline through world points.
    pub fn polyline(&mut self, pts: &[[f32; 2]], c: Colour) {
        for w in pts.windows(2) {
            self.line(w[0], w[1], c);
        }
    }

    /// A polyline drawn `width` pixels wide (square brush; odd widths are exact).
    pub fn thick_polyline(&mut self, pts: &[[f32; 2]], width: usize, c: Colour) {
        for w in pts.windows(2) {
            self.stroke(w[0], w[1], (width / 2) as i64, c);
        }
    }

    /// Fills the polygon through world points (even-odd rule: pixel
    /// centres inside are painted).
    pub fn fill_polygon(&mut self, pts: &[[f32; 2]], c: Colour) {
        if pts.len() < 3 {
            return;
        }
        let px: Vec<[f32; 2]> = pts.iter().map(|p| self.to_pixel(p[0], p[1])).collect();
        let (y0, y1) = px
            .iter()
            .fold((f32::MAX, f32::MIN), |a, p| (a.0.min(p[1]), a.1.max(p[1])));
        let r0 = (y0.floor().max(0.0)) as usize;
        let r1 = (y1.ceil().min(self.height as f32)) as usize;
        let mut xs: Vec<f32> = Vec::new();
        for row in r0..r1 {
            let yc = row as f32 + 0.5;
            xs.clear();
            for k in 0..px.len() {
                let (a, b) = (px[k], px[(k + 1) % px.len()]);
                if (a[1] <= yc) != (b[1] <= yc) {
                    xs.push(a[0] + (yc - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                }
            }
            xs.sort_by(f32::total_cmp);
            for pair in xs.chunks(2) {
                if let [xa, xb] = pair {
                    let c0 = (xa - 0.5).ceil().max(0.0) as usize;
                    let c1 = ((xb - 0.5).floor() + 1.0).min(self.width as f32).max(0.0) as usize;
                    for col in c0..c1 {
                        self.pixels[row * self.width + col] = c as u8;
                    }
                }
            }
        }
    }

    /// The frame as RGB, `[height][width][3]` flattened.
    pub fn to_rgb(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.pixels.len() * 3);
        for &k in &self.pixels {
            out.extend_from_slice(&PALETTE[k as usize]);
        }
        out
    }
}

/// Every colour, by palette index.
const ALL: [Colour; 15] = [
    Colour::Background,
    Colour::RoadEdge,
    Colour::Lane,
    Colour::RoadLine,
    Colour::Crosswalk,
    Colour::SignalStop,
    Colour::SignalCaution,
    Colour::SignalGo,
    Colour::Log,
    Colour::Idm,
    Colour::External,
    Colour::Policy,
    Colour::Kinematic,
    Colour::Route,
    Colour::SdcOutline,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygons_fill_their_inside_only() {
        let mut c = Canvas::new(40, 30, [0.0, 0.0], 1.0);
        c.fill_polygon(
            &[[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]],
            Colour::Idm,
        );
        assert_eq!(c.get(20, 15), Colour::Idm);
        assert_eq!(c.get(16, 11), Colour::Idm);
        assert_eq!(c.get(26, 15), Colour::Background);
        assert_eq!(c.get(2, 2), Colour::Background);
        c.line([-20.0, 14.0], [20.0, 14.0], Colour::Lane);
        assert_eq!(c.get(0, 1), Colour::Lane);
        assert_eq!(c.to_rgb().len(), 40 * 30 * 3);
    }
}
