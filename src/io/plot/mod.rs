//! Plots and pictures drawn with plotters: axes with ticks and labels, units from the
//! monitor names, legends and colour bars, in a font embedded in the binary (DejaVu
//! Sans, `assets/fonts`), so that a fresh machine needs no system fonts. PNG or SVG by
//! the file's extension; every file written atomically.
//!
//! - [`field`]: a cell field with its colour bar (linear or logarithmic), the time;
//! - [`series`]: monitors against time, stacked panels sharing the time axis, the
//!   averaging window shaded and the window's mean ± standard error drawn;
//! - [`figure`]: several runs: snapshots of one field side by side with one colour bar,
//!   the study's measures against a key with error bars.

pub mod field;
pub mod figure;
pub mod series;

use std::io;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::io::output::write_atomic;

/// The font family every text of the plots is drawn in.
pub const FONT: &str = "sans-serif";

/// DejaVu Sans, its licence beside it in `assets/fonts`.
static DEJAVU_SANS: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Registers the embedded font under [`FONT`] (once).
fn font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU_SANS)
            .map_err(|_| "the embedded font")
            .expect("DejaVu Sans is a valid font");
    });
}

/// A picture or plot: its size and how it draws itself on any plotters backend.
pub trait Drawing {
    /// Width and height, pixels.
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Draws `d` into `path`: SVG for a `.svg` file, else PNG.
pub fn write(path: &Path, d: &impl Drawing) -> io::Result<()> {
    font();
    let (w, h) = d.size();
    let bytes = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"))
    {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
            d.draw(&root).map_err(io::Error::other)?;
            root.present()
                .map_err(|e| io::Error::other(e.to_string()))?;
        }
        svg.into_bytes()
    } else {
        let mut rgb = vec![255u8; 3 * w as usize * h as usize];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            d.draw(&root).map_err(io::Error::other)?;
            root.present()
                .map_err(|e| io::Error::other(e.to_string()))?;
        }
        png_bytes(&rgb, w, h)?
    };
    write_atomic(path, &bytes)
}

/// An RGB buffer as a PNG file's bytes.
fn png_bytes(rgb: &[u8], w: u32, h: u32) -> io::Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(io::Error::other)?;
        wr.write_image_data(rgb).map_err(io::Error::other)?;
    }
    Ok(out)
}

/// A plotters error as text.
fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The quantity and unit a monitor's name carries: `solids_flux_kg_m2s` is the solids
/// flux in kg/(m² s). Names end in their SI unit, words joined by `_`.
pub fn quantity_and_unit(name: &str) -> (String, &'static str) {
    // The study's measures by their usual names.
    match name {
        "solids_flux_kg_m2s" => return ("solids flux".into(), "kg/(m² s)"),
        "alpha_std" => return ("std of α_s".into(), ""),
        "alpha_std_raw" => return ("std of α_s, unsmoothed".into(), ""),
        "theta_mass_avg_m2_s2" => return ("mass-averaged Θ".into(), "m²/s²"),
        "theta_parcel_avg_m2_s2" => return ("parcels' mass-averaged Θ_p".into(), "m²/s²"),
        "mean_pressure_gradient_pa_m" => return ("mean pressure gradient G".into(), "Pa/m"),
        _ => {}
    }
    const UNITS: &[(&str, &str)] = &[
        ("_kg_m2s", "kg/(m² s)"),
        ("_m2_s2", "m²/s²"),
        ("_pa_m", "Pa/m"),
        ("_j_m", "J/m"),
        ("_kg_m", "kg/m"),
        ("_m_s", "m/s"),
        ("_1_s", "1/s"),
        ("_w_m3", "W/m³"),
        ("_pa", "Pa"),
        ("_s", "s"),
        ("_m", "m"),
        ("_rel", "relative"),
        ("_count", "count"),
    ];
    for (suffix, unit) in UNITS {
        if let Some(stem) = name.strip_suffix(suffix) {
            return (stem.replace('_', " "), unit);
        }
    }
    (name.replace('_', " "), "")
}

/// A quantity with its unit for an axis: `solids flux (kg/(m² s))`.
pub fn axis_label(name: &str) -> String {
    match quantity_and_unit(name) {
        (q, "") => q,
        (q, u) => format!("{q} ({u})"),
    }
}

/// A tick value: three significant digits, in scientific form outside [1e-3, 1e4).
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{v:.1e}")
    } else {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

/// The pixel rectangle of a chart's data area, (left, top, right, bottom), the last
/// column and row inside.
pub type PixelRect = (i32, i32, i32, i32);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_their_units() {
        assert_eq!(axis_label("solids_flux_kg_m2s"), "solids flux (kg/(m² s))");
        assert_eq!(
            axis_label("theta_mass_avg_m2_s2"),
            "mass-averaged Θ (m²/s²)"
        );
        assert_eq!(
            axis_label("superficial_velocity_m_s"),
            "superficial velocity (m/s)"
        );
        assert_eq!(axis_label("alpha_std"), "std of α_s");
        assert_eq!(axis_label("parcels"), "parcels");
        assert_eq!(tick(0.0123), "0.0123");
        assert_eq!(tick(159.0), "159");
        assert_eq!(tick(2.5e-5), "2.5e-5");
    }
}
