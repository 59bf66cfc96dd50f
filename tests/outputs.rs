//! The output files of a short DDPM run parse back: the VTK files have their arrays
//! declared with the right sizes in the appended block (and ParaView's XML reader
//! needs nothing more), the `.pvd` series name files that exist, the PNGs decode to
//! the stated size, monitors.csv and summary.json parse.

mod common;

use std::fs;
use std::path::Path;

/// (name, components, offset) of every DataArray in the XML part, and the XML text.
fn arrays(path: &Path) -> (Vec<(String, usize, usize)>, Vec<u8>, usize) {
    let bytes = fs::read(path).unwrap();
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .expect("appended data");
    let xml = String::from_utf8(bytes[..at].to_vec()).unwrap() + "</VTKFile>";
    // The XML part is well-formed (closing what the appended block leaves open).
    let xml_closed = xml.replace("</VTKFile>", "").trim_end().to_string();
    let mut reader = quick_xml::Reader::from_str(&xml_closed);
    let mut found = Vec::new();
    let mut depth = 0i32;
    loop {
        match reader.read_event().unwrap() {
            quick_xml::events::Event::Eof => break,
            quick_xml::events::Event::Start(_) => depth += 1,
            quick_xml::events::Event::End(_) => depth -= 1,
            quick_xml::events::Event::Empty(e) if e.name().as_ref() == "DataArray" => {
                let attr = |k: &str| {
                    e.attributes()
                        .map(|a| a.unwrap())
                        .find(|a| a.key.as_ref() == k)
                        .map(|a| a.value.to_string())
                };
                let comps = attr("NumberOfComponents").map_or(1, |v| v.parse().unwrap());
                found.push((
                    attr("Name").unwrap(),
                    comps,
                    attr("offset").unwrap().parse().unwrap(),
                ));
            }
            _ => {}
        }
    }
    // Open: VTKFile, the dataset element (ImageData/PolyData) and its Piece are closed
    // after the appended block; everything else is balanced.
    assert_eq!(depth, 1, "{}: unbalanced XML", path.display());
    let start = at + marker.len() + 2; // "\n_"
    (found, bytes, start)
}

/// A Δt that does not divide the end time ends the run at its last step short of it
/// (1 ms in steps of 0.3 ms: 3 steps, 0.9 ms), and that step's state is the final one
/// written: the fields at 0, at the first step past 0.5 ms and at 0.9 ms. (The final
/// output was once due at the end time only, and such a run ended without it.)
#[test]
fn the_last_step_is_written_when_the_step_does_not_divide_the_end() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    common::small_ktgf_run(
        &out,
        &[
            "time.dt=3e-4",
            "time.end=0.001",
            "output.fields_interval=0.0005",
        ],
    );
    let pvd = fs::read_to_string(out.join("fields.pvd")).unwrap();
    let times: Vec<f64> = pvd
        .split("timestep=\"")
        .skip(1)
        .map(|s| s[..s.find('"').unwrap()].parse().unwrap())
        .collect();
    assert_eq!(times.len(), 3, "{pvd}");
    assert!(
        (times[1] - 6e-4).abs() < 1e-12 && (times[2] - 9e-4).abs() < 1e-12,
        "{times:?}"
    );
    assert_eq!(fs::read_dir(out.join("pictures")).unwrap().count(), 3);
}

#[test]
fn short_run_writes_fields_parcels_pictures_and_series() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    common::small_ktgf_run(
        &out,
        &[
            "time.end=0.003",
            "output.fields_interval=0.001",
            "output.parcels_every=2",
        ],
    );
    let (nx, ny) = (16usize, 24usize);
    // Four outputs: t = 0, 1, 2, 3 ms.
    let files = common::pvd_files(&out.join("fields.pvd"));
    assert_eq!(files.len(), 4, "{files:?}");
    for f in &files {
        let (arr, bytes, start) = arrays(&out.join(f));
        let names: Vec<&str> = arr.iter().map(|a| a.0.as_str()).collect();
        for want in [
            "alpha_s",
            "gas_velocity_m_s",
            "gas_pressure_pa",
            "solids_velocity_m_s",
            "theta_m2_s2",
            "solids_pressure_pa",
        ] {
            assert!(names.contains(&want), "{f}: no {want} in {names:?}");
        }
        let mut end = 0;
        for (name, comps, offset) in &arr {
            let k = start + offset;
            let n = u64::from_le_bytes(bytes[k..k + 8].try_into().unwrap()) as usize;
            assert_eq!(n, nx * ny * comps * 8, "{f}: array {name}");
            end = end.max(offset + 8 + n);
            // The values decode to finite numbers.
            for c in bytes[k + 8..k + 8 + n].chunks_exact(8) {
                assert!(
                    f64::from_le_bytes(c.try_into().unwrap()).is_finite(),
                    "{f}: {name}"
                );
            }
        }
        assert_eq!(
            &bytes[start + end..],
            b"\n  </AppendedData>\n</VTKFile>\n",
            "{f}: appended block size"
        );
    }
    let pfile = common::pvd_files(&out.join("parcels.pvd")).pop().unwrap();
    let (arr, bytes, start) = arrays(&out.join(&pfile));
    let points = arr.iter().find(|a| a.0 == "Points").unwrap();
    let n = u64::from_le_bytes(
        bytes[start + points.2..start + points.2 + 8]
            .try_into()
            .unwrap(),
    ) as usize
        / 24;
    // 10 parcels a cell, every second one written.
    assert_eq!(n, nx * ny * 10 / 2);
    assert!(arr.iter().any(|a| a.0 == "theta") && arr.iter().any(|a| a.0 == "velocity"));
    // PNGs decode to the size the picture layout gives.
    let pics: Vec<_> = fs::read_dir(out.join("pictures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(pics.len(), 4);
    let grid = ddpm::grid::Grid::new(nx, ny, 0.024, 0.036);
    let (w, h) = {
        use ddpm::io::plot::{Drawing, field::FieldPicture, field::Scale};
        let values = vec![0.0; nx * ny];
        let scale = Scale::Linear { lo: 0.0, hi: 1.0 };
        let (w, h) = FieldPicture::new(&grid, &values, "alpha_s", 0.0, scale).size();
        (w as usize, h as usize)
    };
    for p in pics {
        let dec = png::Decoder::new(std::io::BufReader::new(fs::File::open(&p).unwrap()));
        let reader = dec.read_info().unwrap();
        assert_eq!(
            (reader.info().width as usize, reader.info().height as usize),
            (w, h),
            "{}",
            p.display()
        );
    }
    let csv = fs::read_to_string(out.join("monitors.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for col in [
        "time_s",
        "solids_flux_kg_m2s",
        "alpha_std",
        "alpha_std_raw",
        "theta_mass_avg_m2_s2",
        "parcels",
    ] {
        assert!(header.contains(&col), "monitors.csv lacks {col}");
    }
    for line in csv.lines().skip(1) {
        assert_eq!(line.split(',').count(), header.len());
        assert!(line.split(',').all(|v| v.parse::<f64>().is_ok()));
    }
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let flux = &summary["solids_flux_kg_m2s"];
    assert!(flux["mean"].is_number() && flux["from_s"].is_number() && flux["to_s"].is_number());
}
