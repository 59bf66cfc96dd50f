//! The plots and pictures decoded and checked for what they must show: the size asked
//! for, a field's colours in the cells' places, a series' extremes at the pixel rows
//! its axis implies, the SVG form of each.

use ddpm::grid::Grid;
use ddpm::io::plot::field::{FieldPicture, Scale};
use ddpm::io::plot::series::{CURVE, MonitorPlot, WindowMean};
use ddpm::io::plot::{self, Drawing};
use ddpm::simulation::MonitorTable;
use std::fs;

/// The RGB pixels, width and height of a PNG file.
fn decode(path: &std::path::Path) -> (Vec<u8>, usize, usize) {
    let dec = png::Decoder::new(std::io::BufReader::new(fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    (buf, info.width as usize, info.height as usize)
}

fn pixel(rgb: &[u8], w: usize, x: i32, y: i32) -> [u8; 3] {
    let k = 3 * (y as usize * w + x as usize);
    [rgb[k], rgb[k + 1], rgb[k + 2]]
}

/// A field set to a known pattern (a linear ramp in x, a step in y, on a linear and on
/// a logarithmic scale): at the centre of every cell the picture carries the colour map's
/// colour of that cell's value, the grid's rows bottom to top.
#[test]
fn a_field_picture_shows_each_cell_in_its_colour_and_place() {
    let g = Grid::new(12, 20, 0.012, 0.020);
    let values: Vec<f64> = (0..g.n_cells())
        .map(|c| {
            let (i, j) = (c % g.nx, c / g.nx);
            (1 + i) as f64 * 1e-3 * if j >= 10 { 10.0 } else { 1.0 }
        })
        .collect();
    let tmp = tempfile::tempdir().unwrap();
    for scale in [Scale::linear_of(&values), Scale::Log { lo: 1e-3, hi: 0.12 }] {
        let pic = FieldPicture::new(&g, &values, "alpha_s", 0.25, scale);
        let path = tmp.path().join("f.png");
        plot::write(&path, &pic).unwrap();
        let (rgb, w, h) = decode(&path);
        assert_eq!((w as u32, h as u32), pic.size());
        let (x0, y0, x1, y1) = pic.data_area.get().unwrap();
        let (cw, ch) = (
            (x1 - x0 + 1) as f64 / g.nx as f64,
            (y1 - y0 + 1) as f64 / g.ny as f64,
        );
        for j in 0..g.ny {
            for i in 0..g.nx {
                let px = x0 + ((i as f64 + 0.5) * cw) as i32;
                let py = y1 - ((j as f64 + 0.5) * ch) as i32;
                let c = scale.colour(values[g.cell(i, j)]);
                let got = pixel(&rgb, w, px, py);
                let close = got
                    .iter()
                    .zip([c.0, c.1, c.2])
                    .all(|(a, b)| a.abs_diff(b) <= 2);
                assert!(
                    close,
                    "{scale:?} cell ({i}, {j}) at ({px}, {py}): {got:?} for {c:?}"
                );
            }
        }
        // SVG too.
        let svg = tmp.path().join("f.svg");
        plot::write(&svg, &pic).unwrap();
        let text = fs::read_to_string(&svg).unwrap();
        assert!(
            text.starts_with("<svg") && text.contains("α_s at t = 0.25 s"),
            "{}",
            &text[..200]
        );
    }
}

/// A series of known extremes: in its panel the curve's highest and lowest pixels lie at
/// the rows its value range maps them to (within two pixels: the line's width and the
/// rounding of the mapping), and the size is that asked for.
#[test]
fn a_monitor_plot_puts_the_extremes_where_its_axis_says() {
    let mut table = MonitorTable::new(vec![
        "time_s".into(),
        "dt_s".into(),
        "solids_flux_kg_m2s".into(),
    ]);
    for k in 0..=200 {
        let t = k as f64 * 0.005;
        // Both extremes (t = 0.13 and 0.39 s) in the left half, away from the legend.
        table.push(vec![t, 1e-4, 50.0 + 20.0 * (12.0 * t).sin()]);
    }
    let values: Vec<f64> = table.rows.iter().map(|r| r[2]).collect();
    let (vmin, vmax) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let mean = WindowMean {
        mean: 55.0,
        stderr: 1.0,
    };
    let drawing = MonitorPlot::new(
        &table,
        vec![("solids_flux_kg_m2s".into(), Some(mean))],
        Some((0.5, 1.0)),
    );
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("m.png");
    plot::write(&path, &drawing).unwrap();
    let (rgb, w, h) = decode(&path);
    assert_eq!((w as u32, h as u32), drawing.size());
    let layout = drawing.layout.borrow();
    let ((x0, y0, x1, y1), (lo, hi)) = layout[0];
    assert_eq!((lo, hi), MonitorPlot::value_range(&values, Some(mean)));
    let row = |v: f64| y0 as f64 + (hi - v) / (hi - lo) * (y1 - y0) as f64;
    let is_curve = |p: [u8; 3]| {
        p.iter()
            .zip([CURVE.0, CURVE.1, CURVE.2])
            .all(|(a, b)| a.abs_diff(b) <= 40)
    };
    // The legend's sample of the curve sits in the upper right: leave that corner out.
    let rows: Vec<i32> = (y0..=y1)
        .filter(|&y| (x0..x0 + (x1 - x0) / 2).any(|x| is_curve(pixel(&rgb, w, x, y))))
        .collect();
    let (top, bottom) = (*rows.first().unwrap(), *rows.last().unwrap());
    assert!(
        (top as f64 - row(vmax)).abs() <= 2.0,
        "top row {top} for {}",
        row(vmax)
    );
    assert!(
        (bottom as f64 - row(vmin)).abs() <= 2.0,
        "bottom row {bottom} for {}",
        row(vmin)
    );
}

/// `ddpm figure` of two short runs that differ in their loading: the snapshots (one
/// panel a run, PNG and SVG) and the measures against the loading; a field the runs do
/// not have is refused with the ones they have.
#[test]
fn figures_of_several_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let mut dirs = Vec::new();
    for a in ["0.01", "0.02"] {
        let d = tmp.path().join(a);
        let out = assert_cmd::Command::cargo_bin("ddpm")
            .unwrap()
            .args([
                "run",
                "riser-ktgf",
                "--set",
                "grid.lx=0.024",
                "--set",
                "grid.ly=0.036",
            ])
            .args([
                "--set",
                "ktgf.hot_square={center=[0.012,0.018],size=0.006,theta=1.0}",
            ])
            .args([
                "--set",
                "time.end=0.004",
                "--set",
                "output.statistics_start=0.0",
            ])
            .args(["--set", "output.monitor_interval=0.001"])
            .args(["--set", &format!("solids.volume_fraction={a}"), "--out"])
            .arg(&d)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(d.join("monitors.png").is_file(), "a run draws its monitors");
        dirs.push(d);
    }
    let figure = |args: &[&str], out: &std::path::Path| {
        assert_cmd::Command::cargo_bin("ddpm")
            .unwrap()
            .arg("figure")
            .args(args)
            .args(&dirs)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    for name in ["snap.png", "snap.svg"] {
        let out = figure(
            &["snapshots", "--rows", "case.name"],
            &tmp.path().join(name),
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let (_, w, h) = decode(&tmp.path().join("snap.png"));
    assert!(w > 2 * 260 && h > 200, "{w} × {h}");
    let out = figure(
        &["measures", "--series", "case.name"],
        &tmp.path().join("m.png"),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(decode(&tmp.path().join("m.png")).1, 3 * 380);
    let out = figure(
        &["snapshots", "--field", "nothing"],
        &tmp.path().join("x.png"),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no field nothing; it has alpha_s"));
}
