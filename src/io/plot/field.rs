//! A picture of a cell field: the cells in a colour map (viridis), axes in metres, a
//! colour bar with ticks and the field's unit, the simulated time in the title; the
//! colour scale linear or logarithmic (a riser's α_s spans decades: dilute regions and
//! clusters both show only on a logarithmic one).

use std::cell::Cell;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Drawing, FONT, PixelRect, err, tick};
use crate::grid::Grid;

/// How values map to colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    /// [lo, hi] linearly.
    Linear { lo: f64, hi: f64 },
    /// [lo, hi] by decades (lo > 0); values at or below lo take the lowest colour.
    Log { lo: f64, hi: f64 },
}

impl Scale {
    /// The linear scale from 0 (or the smallest value, if negative) to the largest.
    pub fn linear_of(values: &[f64]) -> Scale {
        let (lo, hi) = finite_range(values);
        let lo = lo.min(0.0);
        Scale::Linear {
            lo,
            hi: if hi > lo { hi } else { lo + 1.0 },
        }
    }

    /// The logarithmic scale over the positive values, at most `decades` below the
    /// largest.
    pub fn log_of(values: &[f64], decades: f64) -> Scale {
        let hi = values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        if hi <= 0.0 {
            return Scale::Log { lo: 1e-6, hi: 1.0 };
        }
        let smallest = values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && *v > 0.0)
            .fold(hi, f64::min);
        let lo = smallest.max(hi * 10f64.powf(-decades));
        Scale::Log {
            lo: if lo < hi { lo } else { hi / 10.0 },
            hi,
        }
    }

    /// The position of `v` on the scale, 0 to 1.
    pub fn position(&self, v: f64) -> f64 {
        let t = match *self {
            Scale::Linear { lo, hi } => (v - lo) / (hi - lo),
            Scale::Log { lo, hi } => {
                if v > lo {
                    (v.ln() - lo.ln()) / (hi.ln() - lo.ln())
                } else {
                    0.0
                }
            }
        };
        if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) }
    }

    /// The colour of `v`.
    pub fn colour(&self, v: f64) -> RGBColor {
        let c = colorous::VIRIDIS.eval_continuous(self.position(v));
        RGBColor(c.r, c.g, c.b)
    }

    fn range(&self) -> (f64, f64) {
        match *self {
            Scale::Linear { lo, hi } | Scale::Log { lo, hi } => (lo, hi),
        }
    }
}

/// The smallest and largest finite value (0, 1 where there is none).
pub fn finite_range(values: &[f64]) -> (f64, f64) {
    let (lo, hi) = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo <= hi { (lo, hi) } else { (0.0, 1.0) }
}

/// The symbol and unit of an output field by its name.
pub fn field_label(name: &str) -> String {
    match name {
        "alpha_s" => "α_s".into(),
        "alpha_s_raw" => "α_s (unsmoothed)".into(),
        "alpha_g" => "α_g".into(),
        "theta_m2_s2" => "Θ (m²/s²)".into(),
        "gas_speed" | "gas_speed_m_s" => "gas speed (m/s)".into(),
        "solids_speed" | "solids_speed_m_s" => "solids speed |u_s| (m/s)".into(),
        other => super::axis_label(other),
    }
}

/// A field picture of one grid.
pub struct FieldPicture<'a> {
    pub grid: &'a Grid,
    /// One value a cell, in the grid's order.
    pub values: &'a [f64],
    /// The field's name (its symbol and unit come from it, [`field_label`]).
    pub name: &'a str,
    pub time: f64,
    pub scale: Scale,
    /// Where the cells were drawn, in pixels, once drawn.
    pub data_area: Cell<Option<PixelRect>>,
}

impl<'a> FieldPicture<'a> {
    pub fn new(grid: &'a Grid, values: &'a [f64], name: &'a str, time: f64, scale: Scale) -> Self {
        FieldPicture {
            grid,
            values,
            name,
            time,
            scale,
            data_area: Cell::new(None),
        }
    }

    /// Pixels a cell.
    fn cell_pixels(&self) -> u32 {
        (600 / self.grid.nx.max(self.grid.ny) as u32).clamp(1, 8)
    }
}

/// Left and bottom label areas, the title's height, the colour bar's width with its
/// labels, pixels.
const Y_LABELS: u32 = 62;
const X_LABELS: u32 = 40;
const TITLE: u32 = 34;
const BAR: u32 = 120;
const MARGIN: u32 = 10;

impl Drawing for FieldPicture<'_> {
    fn size(&self) -> (u32, u32) {
        let s = self.cell_pixels();
        (
            MARGIN + Y_LABELS + self.grid.nx as u32 * s + BAR + MARGIN,
            TITLE + MARGIN + self.grid.ny as u32 * s + X_LABELS + MARGIN,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let (w, _) = self.size();
        let (main, bar) = root.split_horizontally(w - BAR);
        let title = format!("{} at t = {} s", field_label(self.name), tick(self.time));
        let area = draw_cells(&main, self.grid, self.values, self.scale, &title)?;
        self.data_area.set(Some(area));
        colour_bar(&bar, self.scale, &field_label(self.name), (area.1, area.3))
    }
}

/// Draws the cells of a field on `area` with axes in metres and a title; returns the
/// data area's pixels.
pub(super) fn draw_cells<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    g: &Grid,
    values: &[f64],
    scale: Scale,
    title: &str,
) -> Result<PixelRect, String> {
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .caption(title, (FONT, if title.len() > 30 { 13 } else { 18 }))
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(0.0..g.lx(), 0.0..g.ly())
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_labels(4)
        .y_labels(6)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(err)?;
    chart
        .draw_series((0..g.ny).flat_map(|j| {
            (0..g.nx).map(move |i| {
                let (x, y) = (i as f64 * g.dx, j as f64 * g.dy);
                Rectangle::new(
                    [(x, y), (x + g.dx, y + g.dy)],
                    scale.colour(values[g.cell(i, j)]).filled(),
                )
            })
        }))
        .map_err(err)?;
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    Ok((xs.start, ys.start, xs.end - 1, ys.end - 1))
}

/// A vertical colour bar over the pixel rows `rows` of `area`, with ticks (decades on a
/// logarithmic scale) and the label.
pub(super) fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scale: Scale,
    label: &str,
    rows: (i32, i32),
) -> Result<(), String> {
    let (top, bottom) = rows;
    let (_, h) = area.dim_in_pixel();
    let (lo, hi) = scale.range();
    let builder = |area| {
        let mut b = ChartBuilder::on(area);
        b.margin_top(top as u32)
            .margin_bottom((h as i32 - bottom - 1).max(0) as u32)
            .margin_left(8)
            .margin_right(8)
            .y_label_area_size(0)
            .right_y_label_area_size(70);
        b
    };
    let steps = 128;
    match scale {
        Scale::Linear { .. } => {
            let mut c = builder(area)
                .build_cartesian_2d(0.0..1.0, lo..hi)
                .map_err(err)?;
            c.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .y_desc(label)
                .y_labels(6)
                .y_label_formatter(&|v| tick(*v))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .draw()
                .map_err(err)?;
            c.draw_series((0..steps).map(|k| {
                let (a, b) = (
                    lo + (hi - lo) * k as f64 / steps as f64,
                    lo + (hi - lo) * (k + 1) as f64 / steps as f64,
                );
                Rectangle::new([(0.0, a), (1.0, b)], scale.colour(0.5 * (a + b)).filled())
            }))
            .map_err(err)?;
        }
        Scale::Log { .. } => {
            let mut c = builder(area)
                .build_cartesian_2d(0.0..1.0, (lo..hi).log_scale())
                .map_err(err)?;
            c.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .y_desc(format!("{label}, logarithmic"))
                .y_label_formatter(&|v| tick(*v))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .draw()
                .map_err(err)?;
            let f = (hi / lo).powf(1.0 / steps as f64);
            c.draw_series((0..steps).map(|k| {
                let (a, b) = (lo * f.powi(k), lo * f.powi(k + 1));
                Rectangle::new([(0.0, a), (1.0, b)], scale.colour((a * b).sqrt()).filled())
            }))
            .map_err(err)?;
        }
    }
    Ok(())
}
