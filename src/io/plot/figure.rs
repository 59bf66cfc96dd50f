//! Figures of several runs, in the study's manner: snapshots of one field side by side
//! in rows and columns (model in rows, volume fraction in columns, say) with one shared
//! colour bar, and the study's measures against a key (the volume fraction) with error
//! bars, one series per model or variant.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::field::{Scale, colour_bar, draw_cells, field_label};
use super::{Drawing, FONT, axis_label, err, tick};

use crate::grid::Grid;

/// One panel of a snapshot figure: a run's field.
pub struct Snapshot {
    pub grid: Grid,
    pub values: Vec<f64>,
    pub time: f64,
}

/// Snapshots in rows and columns, one colour scale for all.
pub struct SnapshotGrid {
    pub field: String,
    pub row_labels: Vec<String>,
    pub column_labels: Vec<String>,
    /// `panels[row][column]`, `None` where no run has that pair.
    pub panels: Vec<Vec<Option<Snapshot>>>,
    pub scale: Scale,
}

const PANEL_W: u32 = 260;
const BAR_W: u32 = 120;
const ROW_LABEL_W: u32 = 28;
const HEADER_H: u32 = 30;

impl SnapshotGrid {
    fn panel_height(&self) -> u32 {
        let aspect = self
            .panels
            .iter()
            .flatten()
            .flatten()
            .map(|s| s.grid.ly() / s.grid.lx())
            .fold(1.0, f64::max);
        ((PANEL_W - 80) as f64 * aspect) as u32 + 90
    }
}

impl Drawing for SnapshotGrid {
    fn size(&self) -> (u32, u32) {
        (
            ROW_LABEL_W + PANEL_W * self.column_labels.len().max(1) as u32 + BAR_W,
            HEADER_H + self.panel_height() * self.row_labels.len().max(1) as u32,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let (w, h) = self.size();
        let (body, bar) = root.split_horizontally(w - BAR_W);
        let (header, body) = body.split_vertically(HEADER_H);
        header
            .titled(&field_label(&self.field), (FONT, 16))
            .map_err(err)?;
        let ph = self.panel_height();
        for (r, row) in self.panels.iter().enumerate() {
            let band = body.clone().shrink((0, r as u32 * ph), (w - BAR_W, ph));
            let (label, cells) = band.split_horizontally(ROW_LABEL_W);
            label
                .draw(&Text::new(
                    self.row_labels[r].clone(),
                    (4, (ph / 2) as i32),
                    (FONT, 14).into_font().transform(FontTransform::Rotate270),
                ))
                .map_err(err)?;
            for (c, snap) in row.iter().enumerate() {
                let area = cells.clone().shrink((c as u32 * PANEL_W, 0), (PANEL_W, ph));
                let Some(s) = snap else { continue };
                let title = format!("{}, t = {} s", self.column_labels[c], tick(s.time));
                draw_cells(&area, &s.grid, &s.values, self.scale, &title)?;
            }
        }
        let top = HEADER_H as i32 + 40;
        let bottom = (h as i32 - 60).max(top + 10);
        colour_bar(&bar, self.scale, &field_label(&self.field), (top, bottom))
    }
}

/// One series of a measure plot: its label and points (x, mean, standard error).
pub struct MeasureSeries {
    pub label: String,
    pub points: Vec<(f64, f64, f64)>,
}

/// Measures against a key: a panel a measure, one series a model or variant.
pub struct MeasurePlot {
    pub x_label: String,
    /// The measures: the monitor name (its axis label comes from it) and its series.
    pub measures: Vec<(String, Vec<MeasureSeries>)>,
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

impl Drawing for MeasurePlot {
    fn size(&self) -> (u32, u32) {
        (380 * self.measures.len().max(1) as u32, 380)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let panels = root.split_evenly((1, self.measures.len().max(1)));
        for ((name, series), area) in self.measures.iter().zip(panels.iter()) {
            let all: Vec<(f64, f64, f64)> = series.iter().flat_map(|s| s.points.clone()).collect();
            let xs: Vec<f64> = all.iter().map(|p| p.0).collect();
            let ys: Vec<f64> = all
                .iter()
                .flat_map(|p| [p.1 - p.2.max(0.0), p.1 + p.2.max(0.0)])
                .collect();
            let (x0, x1) = super::field::finite_range(&xs);
            let (y0, y1) = super::field::finite_range(&ys);
            let (px, py) = (
                (x1 - x0).max(1e-12) * 0.08,
                (y1 - y0).max(1e-12 * y1.abs().max(1.0)) * 0.08,
            );
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                // Room above the points for the legend.
                .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + 4.0 * py))
                .map_err(err)?;
            chart
                .configure_mesh()
                .bold_line_style(BLACK.mix(0.08))
                .light_line_style(WHITE.mix(0.0))
                .x_desc(self.x_label.as_str())
                .y_desc(axis_label(name))
                .x_labels(5)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .draw()
                .map_err(err)?;
            for (k, s) in series.iter().enumerate() {
                let colour = COLOURS[k % COLOURS.len()];
                chart
                    .draw_series(s.points.iter().map(|&(x, m, e)| {
                        ErrorBar::new_vertical(x, m - e, m, m + e, colour.filled(), 8)
                    }))
                    .map_err(err)?;
                chart
                    .draw_series(LineSeries::new(
                        s.points.iter().map(|&(x, m, _)| (x, m)),
                        colour,
                    ))
                    .map_err(err)?
                    .label(s.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .label_font((FONT, 12))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    }
}
