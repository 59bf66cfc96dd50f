//! Monitors against time: one panel a monitor, stacked and sharing the time axis, each
//! with its axis in the monitor's unit, the averaging window shaded and, where the run's
//! summary has them, the window's mean and its standard error drawn, with a legend.

use std::cell::RefCell;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Drawing, FONT, PixelRect, axis_label, err, tick};
use crate::simulation::MonitorTable;

/// The colour of a monitor's curve, and of its mean.
pub const CURVE: RGBColor = RGBColor(31, 119, 180);
const MEAN: RGBColor = RGBColor(214, 39, 40);
const WINDOW: RGBColor = RGBColor(120, 120, 120);

/// What the averaging window says of one monitor: its mean and standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowMean {
    pub mean: f64,
    pub stderr: f64,
}

/// Stacked panels of monitors.
pub struct MonitorPlot<'a> {
    pub table: &'a MonitorTable,
    /// The monitors, each with its window mean where known.
    pub panels: Vec<(String, Option<WindowMean>)>,
    /// The averaging window [from, to], s.
    pub window: Option<(f64, f64)>,
    /// Each panel's data area and value range, once drawn.
    pub layout: RefCell<Vec<(PixelRect, (f64, f64))>>,
}

const PANEL_HEIGHT: u32 = 190;
const WIDTH: u32 = 960;
const X_LABELS: u32 = 42;

impl<'a> MonitorPlot<'a> {
    pub fn new(
        table: &'a MonitorTable,
        panels: Vec<(String, Option<WindowMean>)>,
        window: Option<(f64, f64)>,
    ) -> Self {
        MonitorPlot {
            table,
            panels,
            window,
            layout: RefCell::new(Vec::new()),
        }
    }

    /// The value range a panel shows: the series' finite range (and its mean's band)
    /// with 5 % of it added at either end.
    pub fn value_range(values: &[f64], mean: Option<WindowMean>) -> (f64, f64) {
        let (mut lo, mut hi) = super::field::finite_range(values);
        if let Some(m) = mean.filter(|m| m.mean.is_finite()) {
            let e = if m.stderr.is_finite() { m.stderr } else { 0.0 };
            lo = lo.min(m.mean - e);
            hi = hi.max(m.mean + e);
        }
        let pad = if hi > lo {
            0.05 * (hi - lo)
        } else {
            0.5 * lo.abs().max(1.0)
        };
        (lo - pad, hi + pad)
    }
}

impl Drawing for MonitorPlot<'_> {
    fn size(&self) -> (u32, u32) {
        (
            WIDTH,
            self.panels.len().max(1) as u32 * PANEL_HEIGHT + X_LABELS,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let t = self.table.column("time_s").ok_or("no time_s column")?;
        let time: Vec<f64> = self.table.rows.iter().map(|r| r[t]).collect();
        let (t0, t1) = super::field::finite_range(&time);
        let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
        let n = self.panels.len();
        let (_, h) = self.size();
        let mut rest = root.clone();
        let mut layout = Vec::new();
        for (k, (name, mean)) in self.panels.iter().enumerate() {
            let last = k + 1 == n;
            let height = if last {
                h - k as u32 * PANEL_HEIGHT
            } else {
                PANEL_HEIGHT
            };
            let (panel, below) = rest.split_vertically(height);
            rest = below;
            let c = self
                .table
                .column(name)
                .ok_or_else(|| format!("no monitor {name}"))?;
            let values: Vec<f64> = self.table.rows.iter().map(|r| r[c]).collect();
            let (lo, hi) = Self::value_range(&values, *mean);
            let mut chart = ChartBuilder::on(&panel)
                .margin(8)
                .margin_right(20)
                .x_label_area_size(if last { X_LABELS } else { 14 })
                .y_label_area_size(88)
                .build_cartesian_2d(t0..t1, lo..hi)
                .map_err(err)?;
            let time_label = |v: &f64| if last { tick(*v) } else { String::new() };
            let mut mesh = chart.configure_mesh();
            mesh.light_line_style(WHITE.mix(0.0))
                .bold_line_style(BLACK.mix(0.08))
                .y_desc(axis_label(name))
                .y_labels(5)
                .x_labels(10)
                .y_label_formatter(&|v| tick(*v))
                .x_label_formatter(&time_label)
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13));
            if last {
                mesh.x_desc("time (s)");
            }
            mesh.draw().map_err(err)?;
            if let Some((from, to)) = self.window {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(from.max(t0), lo), (to.min(t1), hi)],
                        WINDOW.mix(0.12).filled(),
                    )))
                    .map_err(err)?
                    .label("averaging window")
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 18, y + 5)], WINDOW.mix(0.25).filled())
                    });
            }
            let points = time
                .iter()
                .zip(&values)
                .filter(|(t, v)| t.is_finite() && v.is_finite())
                .map(|(&t, &v)| (t, v));
            chart
                .draw_series(LineSeries::new(points, CURVE.stroke_width(1)))
                .map_err(err)?
                .label(axis_label(name))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], CURVE));
            if let (Some(m), Some((from, to))) = (mean.filter(|m| m.mean.is_finite()), self.window)
            {
                let e = if m.stderr.is_finite() { m.stderr } else { 0.0 };
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(from, m.mean - e), (to, m.mean + e)],
                        MEAN.mix(0.25).filled(),
                    )))
                    .map_err(err)?;
                chart
                    .draw_series(LineSeries::new(
                        [(from, m.mean), (to, m.mean)],
                        MEAN.stroke_width(2),
                    ))
                    .map_err(err)?
                    .label(format!("mean {} ± {}", tick(m.mean), tick(e)))
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], MEAN.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .label_font((FONT, 12))
                .draw()
                .map_err(err)?;
            let (xs, ys) = chart.plotting_area().get_pixel_range();
            layout.push(((xs.start, ys.start, xs.end - 1, ys.end - 1), (lo, hi)));
        }
        *self.layout.borrow_mut() = layout;
        Ok(())
    }
}
