//! PNG pictures of a cell field: a perceptual colour map (viridis) with a colour bar,
//! its range, the field's name and the simulated time written in the image.

use std::io;
use std::path::Path;

use crate::grid::Grid;
use crate::io::output::write_atomic;

/// 5 × 7 pixel glyphs for the characters the pictures write (rows top to bottom, the
/// five low bits of each row from left to right).
fn glyph(c: char) -> [u8; 7] {
    match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '=' => [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00],
        '_' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F],
        '+' => [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00],
        '/' => [0x01, 0x02, 0x02, 0x04, 0x08, 0x08, 0x10],
        'b' => [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E],
        'c' => [0x00, 0x00, 0x0E, 0x10, 0x10, 0x11, 0x0E],
        'd' => [0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F],
        'f' => [0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08],
        'i' => [0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E],
        'j' => [0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0C],
        'k' => [0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12],
        'm' => [0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11],
        'n' => [0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11],
        'o' => [0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E],
        'q' => [0x00, 0x00, 0x0D, 0x13, 0x0F, 0x01, 0x01],
        'r' => [0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10],
        'u' => [0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D],
        'v' => [0x00, 0x00, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'w' => [0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0A],
        'x' => [0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11],
        'y' => [0x00, 0x00, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        'z' => [0x00, 0x00, 0x1F, 0x02, 0x04, 0x08, 0x1F],
        'a' => [0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F],
        'e' => [0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E],
        'g' => [0x00, 0x0F, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        'h' => [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11],
        'l' => [0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'p' => [0x00, 0x00, 0x1E, 0x11, 0x1E, 0x10, 0x10],
        's' => [0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E],
        't' => [0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06],
        _ => [0; 7],
    }
}

struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn set(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.w && y < self.h {
            let k = 3 * (x + self.w * y);
            self.rgb[k..k + 3].copy_from_slice(&c);
        }
    }

    /// Encodes the canvas as an 8-bit RGB PNG, written atomically.
    fn save(&self, path: &Path) -> io::Result<()> {
        let mut bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut bytes, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(io::Error::other)?;
            writer
                .write_image_data(&self.rgb)
                .map_err(io::Error::other)?;
        }
        write_atomic(path, &bytes)
    }

    /// Writes `text` with its top-left corner at (x, y), each glyph pixel `s` × `s`.
    fn text(&mut self, x: usize, y: usize, s: usize, text: &str, c: [u8; 3]) {
        for (n, ch) in text.chars().enumerate() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        for a in 0..s {
                            for b in 0..s {
                                self.set(x + (6 * n + col) * s + a, y + row * s + b, c);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Pixels per cell and the picture's layout for a grid.
pub fn picture_size(grid: &Grid) -> (usize, usize, usize) {
    let scale = (600 / grid.ny.max(grid.nx)).clamp(1, 8);
    let (w, h) = (grid.nx * scale + 90, grid.ny * scale + 40);
    (scale, w, h)
}

/// Writes a PNG of `values` (one per cell) on [0, max], max the field's largest value.
pub fn write_png(
    path: &Path,
    grid: &Grid,
    values: &[f64],
    name: &str,
    time: f64,
) -> io::Result<()> {
    let (scale, w, h) = picture_size(grid);
    let mut cv = Canvas {
        w,
        h,
        rgb: vec![255; 3 * w * h],
    };
    let vmax = values.iter().fold(0.0f64, |m, v| m.max(*v));
    let vmax = if vmax > 0.0 { vmax } else { 1.0 };
    let map = colorous::VIRIDIS;
    let colour = |v: f64| {
        let c = map.eval_continuous((v / vmax).clamp(0.0, 1.0));
        [c.r, c.g, c.b]
    };
    let (x0, y0) = (10, 30);
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let c = colour(values[grid.cell(i, j)]);
            // Image rows run top to bottom, the grid's j bottom to top.
            let py = y0 + (grid.ny - 1 - j) * scale;
            for a in 0..scale {
                for b in 0..scale {
                    cv.set(x0 + i * scale + a, py + b, c);
                }
            }
        }
    }
    // Colour bar with its range.
    let (bx, bh) = (x0 + grid.nx * scale + 12, grid.ny * scale);
    for y in 0..bh {
        let c = colour(vmax * (1.0 - y as f64 / (bh.max(2) - 1) as f64));
        for x in 0..14 {
            cv.set(bx + x, y0 + y, c);
        }
    }
    let black = [0, 0, 0];
    cv.text(bx + 18, y0, 1, &format!("{vmax:.3}"), black);
    cv.text(bx + 18, y0 + bh - 7, 1, "0", black);
    cv.text(x0, 8, 2, &format!("{name}  t = {time:.3} s"), black);
    cv.save(path)
}

/// Writes a PNG with one panel per series (name, values) against `time`: the curve,
/// its range and the time range written beside it.
pub fn write_time_series(path: &Path, time: &[f64], series: &[(&str, Vec<f64>)]) -> io::Result<()> {
    let (pw, ph, left, top) = (760usize, 150usize, 90usize, 22usize);
    let (w, h) = (pw + left + 20, series.len() * (ph + top + 20) + 10);
    let mut cv = Canvas {
        w,
        h,
        rgb: vec![255; 3 * w * h],
    };
    let (t0, t1) = (
        time.first().copied().unwrap_or(0.0),
        time.last().copied().unwrap_or(1.0),
    );
    let tspan = if t1 > t0 { t1 - t0 } else { 1.0 };
    let black = [0, 0, 0];
    let grey = [170, 170, 170];
    let line = colorous::VIRIDIS.eval_continuous(0.25);
    for (k, (name, v)) in series.iter().enumerate() {
        let y0 = 10 + k * (ph + top + 20) + top;
        let finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        let (lo, hi) = finite
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let (lo, hi) = if lo < hi {
            (lo, hi)
        } else {
            (lo - 0.5, lo + 0.5)
        };
        for x in 0..pw {
            cv.set(left + x, y0, grey);
            cv.set(left + x, y0 + ph, grey);
        }
        for y in 0..=ph {
            cv.set(left, y0 + y, grey);
            cv.set(left + pw, y0 + y, grey);
        }
        cv.text(left, y0 - top + 4, 2, name, black);
        cv.text(4, y0, 1, &format!("{hi:.3e}"), black);
        cv.text(4, y0 + ph - 7, 1, &format!("{lo:.3e}"), black);
        cv.text(left, y0 + ph + 5, 1, &format!("t = {t0:.3} s"), black);
        cv.text(
            left + pw - 80,
            y0 + ph + 5,
            1,
            &format!("t = {t1:.3} s"),
            black,
        );
        let px = |t: f64| left as f64 + (t - t0) / tspan * pw as f64;
        let py = |x: f64| (y0 + ph) as f64 - (x - lo) / (hi - lo) * ph as f64;
        for i in 1..time.len().min(v.len()) {
            let (a, b) = ((px(time[i - 1]), py(v[i - 1])), (px(time[i]), py(v[i])));
            if !(a.1.is_finite() && b.1.is_finite()) {
                continue;
            }
            let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
            for s in 0..=n {
                let f = s as f64 / n as f64;
                let (x, y) = (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1));
                cv.set(
                    x.round() as usize,
                    y.round() as usize,
                    [line.r, line.g, line.b],
                );
            }
        }
    }
    cv.save(path)
}
