//! A small RGB canvas: filled rectangles, discs and lines, written out as PNG.

use std::path::Path;

use crate::env::Frame;
use crate::error::Result;
use crate::io::write_atomic;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// Colours of trajectories, one per demonstration, cycling.
pub const PALETTE: [Rgb; 6] =
    [[80, 160, 255], [90, 220, 120], [240, 140, 40], [200, 90, 230], [60, 220, 220], [230, 230, 90]];

/// A `width x height` image, origin top-left.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: usize, height: usize, background: Rgb) -> Self {
        Canvas { width, height, rgb: background.repeat(width * height) }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The colour at (x, y).
    pub fn pixel(&self, x: usize, y: usize) -> Rgb {
        let i = 3 * (y * self.width + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Sets one pixel; points outside are ignored.
    pub fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = 3 * (y as usize * self.width + x as usize);
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    /// Fills the rectangle with corners (x0, y0) and (x1, y1), inclusive.
    pub fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: Rgb) {
        let (xa, xb) = (x0.min(x1).round() as i64, x0.max(x1).round() as i64);
        let (ya, yb) = (y0.min(y1).round() as i64, y0.max(y1).round() as i64);
        for y in ya..=yb {
            for x in xa..=xb {
                self.put(x, y, c);
            }
        }
    }

    /// Fills a disc.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, c: Rgb) {
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                if (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= r * r {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// Draws a line `thickness` pixels wide.
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), thickness: f64, c: Rgb) {
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for i in 0..=steps {
            let f = i as f64 / steps as f64;
            self.disc(x0 + f * (x1 - x0), y0 + f * (y1 - y0), thickness / 2.0, c);
        }
    }

    /// Draws an arrow from `from` to `to`, `thickness` pixels wide, its head at `to`.
    pub fn arrow(&mut self, from: (f64, f64), to: (f64, f64), thickness: f64, c: Rgb) {
        self.line(from, to, thickness, c);
        let (dx, dy) = (to.0 - from.0, to.1 - from.1);
        let length = (dx * dx + dy * dy).sqrt();
        if length < 1e-9 {
            return;
        }
        let (ux, uy) = (dx / length, dy / length);
        let head = (3.0 * thickness).max(6.0).min(length / 2.0);
        for side in [-1.0, 1.0] {
            let back = (to.0 - head * (ux - side * 0.6 * uy), to.1 - head * (uy + side * 0.6 * ux));
            self.line(to, back, thickness, c);
        }
    }

    /// The canvas as a [`Frame`].
    pub fn into_frame(self) -> Frame {
        Frame { width: self.width, height: self.height, rgb: self.rgb }
    }

    /// A canvas holding `frame`, scaled up `scale` times.
    pub fn from_frame(frame: &Frame, scale: usize) -> Self {
        let mut c = Canvas::new(frame.width * scale, frame.height * scale, [0, 0, 0]);
        for y in 0..c.height {
            for x in 0..c.width {
                let i = 3 * ((y / scale) * frame.width + x / scale);
                let j = 3 * (y * c.width + x);
                c.rgb[j..j + 3].copy_from_slice(&frame.rgb[i..i + 3]);
            }
        }
        c
    }

    /// Writes the canvas as a PNG file, atomically.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        write_atomic(path, &encode_png(self.width, self.height, &self.rgb))
    }
}

/// PNG bytes of an RGB image.
pub fn encode_png(width: usize, height: usize, rgb: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, width as u32, height as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().expect("PNG header into memory");
        writer.write_image_data(rgb).expect("PNG data into memory");
    }
    out
}
