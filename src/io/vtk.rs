//! VTK XML output for ParaView: the grid fields as ImageData (`.vti`), the parcels as
//! PolyData (`.vtp`), and a `.pvd` collection per series so that a whole run opens in
//! one step. Arrays are stored as appended raw little-endian binary (header UInt64).
//! Extents count points: a grid of nx × ny cells is `0 nx 0 ny 0 0`, with the fields
//! as CellData.

use std::io;
use std::path::{Path, PathBuf};

use crate::grid::Grid;
use crate::io::output::write_atomic;
use crate::models::{OutputField, PointOutput};

/// Collects DataArray headers and the appended binary block.
struct Appended {
    xml: String,
    data: Vec<u8>,
}

impl Appended {
    fn new() -> Self {
        Appended {
            xml: String::new(),
            data: Vec::new(),
        }
    }

    /// Appends one array of 8-byte values and declares it.
    fn array(
        &mut self,
        ty: &str,
        name: &str,
        components: usize,
        values: impl Iterator<Item = [u8; 8]>,
    ) {
        let offset = self.data.len();
        self.data.extend_from_slice(&0u64.to_le_bytes());
        for v in values {
            self.data.extend_from_slice(&v);
        }
        let bytes = (self.data.len() - offset - 8) as u64;
        self.data[offset..offset + 8].copy_from_slice(&bytes.to_le_bytes());
        self.xml.push_str(&format!(
            "        <DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"appended\" offset=\"{offset}\"/>\n"
        ));
    }

    fn array_f64(&mut self, name: &str, components: usize, values: impl Iterator<Item = f64>) {
        self.array("Float64", name, components, values.map(f64::to_le_bytes));
    }

    fn array_i64(&mut self, name: &str, values: impl Iterator<Item = i64>) {
        self.array("Int64", name, 1, values.map(i64::to_le_bytes));
    }

    fn take_xml(&mut self) -> String {
        std::mem::take(&mut self.xml)
    }
}

fn finish(head: String, ap: Appended) -> Vec<u8> {
    let mut out = head.into_bytes();
    out.extend_from_slice(b"  <AppendedData encoding=\"raw\">\n_");
    out.extend_from_slice(&ap.data);
    out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    out
}

/// Writes the cell fields of one time as ImageData.
pub fn write_vti(path: &Path, grid: &Grid, fields: &[OutputField], time: f64) -> io::Result<()> {
    let mut ap = Appended::new();
    for f in fields {
        match f {
            OutputField::Scalar(name, v) => ap.array_f64(name, 1, v.iter().copied()),
            OutputField::Vector(name, v) => {
                ap.array_f64(name, 3, v.iter().flat_map(|a| [a[0], a[1], 0.0]))
            }
        }
    }
    let arrays = ap.take_xml();
    let first_scalar = fields.iter().find_map(|f| match f {
        OutputField::Scalar(n, _) => Some(*n),
        _ => None,
    });
    let head = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <ImageData WholeExtent=\"0 {nx} 0 {ny} 0 0\" Origin=\"0 0 0\" Spacing=\"{dx:e} {dy:e} 1\">\n  <FieldData>\n    <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray>\n  </FieldData>\n    <Piece Extent=\"0 {nx} 0 {ny} 0 0\">\n      <CellData{scalars}>\n{arrays}      </CellData>\n    </Piece>\n  </ImageData>\n",
        nx = grid.nx,
        ny = grid.ny,
        dx = grid.dx,
        dy = grid.dy,
        scalars = first_scalar
            .map(|n| format!(" Scalars=\"{n}\""))
            .unwrap_or_default(),
    );
    write_atomic(path, &finish(head, ap))
}

/// Writes a model's points as PolyData with their data (the first vector and scalar the
/// viewer's defaults).
pub fn write_vtp(path: &Path, points: &PointOutput, time: f64) -> io::Result<()> {
    let n = points.positions.len();
    let mut ap = Appended::new();
    ap.array_f64(
        "Points",
        3,
        points.positions.iter().flat_map(|p| [p[0], p[1], 0.0]),
    );
    let points_xml = ap.take_xml();
    ap.array_i64("connectivity", 0..n as i64);
    ap.array_i64("offsets", 1..=n as i64);
    let verts = ap.take_xml();
    for (name, v) in &points.vectors {
        ap.array_f64(name, 3, v.iter().flat_map(|a| [a[0], a[1], 0.0]));
    }
    for (name, v) in &points.scalars {
        ap.array_f64(name, 1, v.iter().copied());
    }
    for (name, v) in &points.integers {
        ap.array_i64(name, v.iter().copied());
    }
    let data = ap.take_xml();
    let defaults: String = [
        points
            .scalars
            .first()
            .map(|s| format!(" Scalars=\"{}\"", s.0)),
        points
            .vectors
            .first()
            .map(|v| format!(" Vectors=\"{}\"", v.0)),
    ]
    .into_iter()
    .flatten()
    .collect();
    let points = points_xml;
    let head = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n  <FieldData>\n    <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray>\n  </FieldData>\n    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n      <Points>\n{points}      </Points>\n      <Verts>\n{verts}      </Verts>\n      <PointData{defaults}>\n{data}      </PointData>\n    </Piece>\n  </PolyData>\n"
    );
    write_atomic(path, &finish(head, ap))
}

/// A `.pvd` time series, rewritten (atomically) whenever a file is added.
#[derive(Debug, Clone)]
pub struct PvdSeries {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl PvdSeries {
    pub fn new(path: PathBuf) -> Self {
        PvdSeries {
            path,
            entries: Vec::new(),
        }
    }

    /// Adds `file` (relative to the `.pvd`'s folder) at `time`.
    pub fn add(&mut self, time: f64, file: &str) -> io::Result<()> {
        self.entries.push((time, file.to_string()));
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, f) in &self.entries {
            s.push_str(&format!(
                "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>\n"
            ));
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        write_atomic(&self.path, s.as_bytes())
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// The entries, for a checkpoint.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Restores the entries a checkpoint holds (a JSON list of [time, file]).
    pub fn restore(&mut self, v: &serde_json::Value) {
        self.entries = v
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|e| Some((e[0].as_f64()?, e[1].as_str()?.to_string())))
                    .collect()
            })
            .unwrap_or_default();
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// A cell array read back: its name, its number of components and its values.
pub type CellArray = (String, usize, Vec<f64>);

/// The grid, the time and the cell arrays of a `.vti` file this program wrote
/// ([`write_vti`]), or what is wrong with it.
pub fn read_vti(path: &Path) -> Result<(Grid, f64, Vec<CellArray>), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let bad = |m: &str| format!("{}: {m}", path.display());
    let marker = b"<AppendedData encoding=\"raw\">\n_";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .ok_or_else(|| bad("not an ImageData file of ddpm (no appended data)"))?;
    let head = std::str::from_utf8(&bytes[..at]).map_err(|_| bad("its header is not text"))?;
    let data = &bytes[at + marker.len()..];
    let attr = |tag: &str, name: &str| -> Option<String> {
        let t = head.find(tag)?;
        let rest = &head[t..];
        let key = format!("{name}=\"");
        let a = rest.find(&key)? + key.len();
        Some(rest[a..a + rest[a..].find('"')?].to_string())
    };
    let numbers = |s: Option<String>| -> Option<Vec<f64>> {
        s?.split_whitespace().map(|v| v.parse().ok()).collect()
    };
    let extent = numbers(attr("<ImageData", "WholeExtent")).ok_or_else(|| bad("no WholeExtent"))?;
    let spacing = numbers(attr("<ImageData", "Spacing")).ok_or_else(|| bad("no Spacing"))?;
    if extent.len() != 6 || spacing.len() != 3 || extent[1] < 1.0 || extent[3] < 1.0 {
        return Err(bad("an extent or spacing it cannot use"));
    }
    let (nx, ny) = (extent[1] as usize, extent[3] as usize);
    let grid = Grid::new(nx, ny, nx as f64 * spacing[0], ny as f64 * spacing[1]);
    let time = head
        .find("Name=\"TimeValue\"")
        .and_then(|t| {
            let r = &head[t..];
            let a = r.find('>')? + 1;
            r[a..a + r[a..].find('<')?].trim().parse().ok()
        })
        .unwrap_or(f64::NAN);
    let cells = head.find("<CellData").ok_or_else(|| bad("no CellData"))?;
    let mut arrays = Vec::new();
    for decl in head[cells..].split("<DataArray").skip(1) {
        let get = |k: &str| {
            let key = format!("{k}=\"");
            let a = decl.find(&key)? + key.len();
            Some(decl[a..a + decl[a..].find('"')?].to_string())
        };
        let (Some(name), Some(comp), Some(offset)) =
            (get("Name"), get("NumberOfComponents"), get("offset"))
        else {
            continue;
        };
        let (comp, offset): (usize, usize) = (
            comp.parse().map_err(|_| bad("a component count"))?,
            offset.parse().map_err(|_| bad("an offset"))?,
        );
        let len = data
            .get(offset..offset + 8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("eight bytes")) as usize)
            .ok_or_else(|| bad("an array past the end"))?;
        let raw = data
            .get(offset + 8..offset + 8 + len)
            .ok_or_else(|| bad("an array past the end"))?;
        if len != 8 * comp * nx * ny {
            return Err(bad(&format!("array {name} is not one value a cell")));
        }
        let values = raw
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("eight bytes")))
            .collect();
        arrays.push((name, comp, values));
    }
    Ok((grid, time, arrays))
}

/// The files of a `.pvd` series with their times, in the order written.
pub fn read_pvd(path: &Path) -> Result<Vec<(f64, String)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let field = |line: &str, key: &str| -> Option<String> {
        let key = format!("{key}=\"");
        let a = line.find(&key)? + key.len();
        Some(line[a..a + line[a..].find('"')?].to_string())
    };
    Ok(text
        .lines()
        .filter(|l| l.contains("<DataSet"))
        .filter_map(|l| Some((field(l, "timestep")?.parse().ok()?, field(l, "file")?)))
        .collect())
}
