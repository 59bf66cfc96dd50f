//! The writers of a run folder beside the monitors: the VTK fields and parcels with
//! their ParaView series and the PNG pictures, on a schedule of simulated time
//! ([`FieldWriter`]), and the checkpoint of the whole state with the series' progress
//! ([`write_checkpoint`], read back by [`restore`]). Every file is written atomically.

use std::path::{Path, PathBuf};

use serde_json::json;

use crate::fields::state::{StateError, StateReader, StateWriter};
use crate::io::case::Case;
use crate::io::checkpoint;
use crate::io::output::write_atomic;
use crate::io::plot::{self, field::FieldPicture, field::Scale};
use crate::io::vtk;

/// The decades of α_s below its largest value a run's pictures show.
const ALPHA_S_DECADES: f64 = 4.0;
use crate::models::OutputField;
use crate::simulation::{Progress, Simulation};

/// Writes VTK fields, parcels and PNG pictures on a schedule of simulated time.
pub struct FieldWriter {
    /// The run folder.
    pub out: PathBuf,
    pub grid: crate::grid::Grid,
    /// Simulated seconds between outputs; `None`: only the final state.
    pub interval: Option<f64>,
    /// The simulated time of the next output, s.
    pub next: f64,
    /// Every how many parcels one is written (0: none).
    pub parcels_every: usize,
    /// Outputs written so far (the number in the file names).
    pub count: usize,
    pub fields_pvd: vtk::PvdSeries,
    pub parcels_pvd: vtk::PvdSeries,
    /// The first failed write, reported at the end of the run.
    pub error: Option<String>,
}

impl FieldWriter {
    /// Writes the outputs where one is due after the step of `p`: at every multiple of
    /// the interval and at the run's last step (which a Δt that does not divide the end
    /// time puts short of it: 20 s in steps of 1.5e-4 s ends at 19.99995 s). After a
    /// failed write it writes no more.
    pub fn at_step(&mut self, p: &Progress, model: &dyn crate::models::Model) {
        let due = self
            .interval
            .is_some_and(|dt| p.time >= self.next - 1e-9 * dt)
            || p.step >= p.total_steps;
        if due && self.error.is_none() {
            if let Err(e) = self.write(p.time, model) {
                self.error = Some(e.to_string());
            }
            if let Some(dt) = self.interval {
                while self.next <= p.time + 1e-9 * dt {
                    self.next += dt;
                }
            }
        }
    }

    /// Writes the fields (and parcels) of `model` at `time` as the next output.
    pub fn write(&mut self, time: f64, model: &dyn crate::models::Model) -> std::io::Result<()> {
        self.count += 1;
        let n = self.count;
        let fields = model.output_fields();
        let vti = format!("vtk/fields_{n:06}.vti");
        vtk::write_vti(&self.out.join(&vti), &self.grid, &fields, time)?;
        self.fields_pvd.add(time, &vti)?;
        let points = (self.parcels_every > 0)
            .then(|| model.output_points(self.parcels_every))
            .flatten();
        if let Some(p) = points {
            let vtp = format!("vtk/parcels_{n:06}.vtp");
            vtk::write_vtp(&self.out.join(&vtp), &p, time)?;
            self.parcels_pvd.add(time, &vtp)?;
        }
        // The picture: α_s where there are solids, else the gas speed.
        let alpha = fields.iter().find_map(|f| match f {
            OutputField::Scalar("alpha_s", v) => Some(("alpha_s", v.clone())),
            _ => None,
        });
        let speed = || {
            fields.iter().find_map(|f| match f {
                OutputField::Vector("gas_velocity_m_s", v) => {
                    Some(("gas_speed", v.iter().map(|a| a[0].hypot(a[1])).collect()))
                }
                _ => None,
            })
        };
        if let Some((name, values)) = alpha.or_else(speed) {
            let png = self.out.join(format!("pictures/{name}_{n:06}.png"));
            let scale = if name == "alpha_s" {
                // A riser's α_s spans decades: dilute regions and clusters both show.
                Scale::log_of(&values, ALPHA_S_DECADES)
            } else {
                Scale::linear_of(&values)
            };
            let picture = FieldPicture::new(&self.grid, &values, name, time, scale);
            plot::write(&png, &picture)?;
        }
        Ok(())
    }

    /// Copies the latest picture in `pictures/` (by its zero-padded number: that of the
    /// end time, once a run has finished, also for a run resumed at its end time, which
    /// writes none) into the run folder itself as `{field}_final.png`, beside
    /// `summary.json`: the snapshot that is kept when the bulky outputs are not (a run
    /// extended with `ddpm resume --until` replaces it). Returns the copy's file name.
    pub fn keep_last_picture(&self) -> std::io::Result<Option<String>> {
        let dir = self.out.join("pictures");
        let file = std::fs::read_dir(&dir)?
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|f| f.ends_with(".png"))
            .max_by(|a, b| a.rsplit('_').next().cmp(&b.rsplit('_').next()));
        let Some(file) = file else {
            return Ok(None);
        };
        let field = file.rsplit_once('_').map_or(file.as_str(), |(f, _)| f);
        let kept = format!("{field}_final.png");
        let bytes = std::fs::read(dir.join(&file))?;
        write_atomic(&self.out.join(&kept), &bytes)?;
        Ok(Some(kept))
    }
}

/// Puts a checkpoint's state into `sim`, after checking that it is of this case and
/// grid and that the payload holds exactly the state.
pub fn restore<M: crate::models::Model>(
    case: &Case,
    header: &serde_json::Value,
    payload: &[u8],
    sim: &mut Simulation<M>,
) -> Result<(), String> {
    let cells = json!([case.grid.nx, case.grid.ny]);
    if header["case"] != json!(case.name) || header["cells"] != cells {
        return Err(format!(
            "the checkpoint is of case {} on {} cells, not of this case",
            header["case"], header["cells"]
        ));
    }
    let mut r = StateReader::new(payload);
    sim.load_state(&mut r)
        .and_then(|_| {
            if r.finished() {
                Ok(())
            } else {
                Err(StateError("it has data left over".into()))
            }
        })
        .map_err(|e| e.to_string())
}

/// Writes a checkpoint of the simulation and the field series.
pub fn write_checkpoint<M: crate::models::Model>(
    out: &Path,
    case: &Case,
    sim: &Simulation<M>,
    f: &FieldWriter,
) -> std::io::Result<()> {
    let mut w = StateWriter::default();
    sim.save_state(&mut w);
    let header = json!({
        "case": case.name,
        "cells": [case.grid.nx, case.grid.ny],
        "step": sim.step,
        "time_s": sim.time,
        "code_version": env!("CARGO_PKG_VERSION"),
        "field_outputs": f.count,
        "next_field_s": f.next,
        "fields_pvd": f.fields_pvd.entries(),
        "parcels_pvd": f.parcels_pvd.entries(),
        // The case the state was computed with, for `ddpm resume` to tell a changed
        // model from a changed end.
        "case_file": case.source,
    });
    checkpoint::write(&out.join("checkpoint.bin"), &header, &w.buf)
}
