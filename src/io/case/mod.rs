//! Case files: the TOML schema, its validation, and the resolved [`Case`].
//!
//! Every key is documented in `docs/CASE_FILES.md`. A case file is refused before
//! anything runs when it has an unknown key, a value of the wrong type or a
//! non-physical value; the error names the file, the line and the key
//! ([`CaseError`]). Built-in cases are embedded in the binary ([`builtin`]).

mod builtin;
mod overrides;
mod schema;
mod validate;

pub use builtin::*;
use overrides::{apply_overrides, key_path_at, line_col, span_of};
pub use schema::*;
use validate::validate;

use std::fmt;
use std::path::Path;

use crate::boundary::Boundaries;
use crate::grid::Grid;
use crate::models::ddpm::SolidsSettings;
use crate::models::gas::GasSettings;
use crate::models::granular::KtgfSettings;

/// A refused case file: where, which key, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseError {
    pub file: String,
    /// 1-based line and column, when the position is known.
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// Dotted key path, e.g. `grid.nx`.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for CaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        write!(f, ": ")?;
        if let Some(key) = &self.key {
            write!(f, "key `{key}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for CaseError {}

/// The validated solids of a DDPM case.
#[derive(Debug, Clone)]
pub struct Solids {
    pub settings: SolidsSettings,
    pub volume_fraction: f64,
    pub parcels_per_cell: f64,
    pub velocity: [f64; 2],
}

/// The validated KTGF of a case.
#[derive(Debug, Clone)]
pub struct KtgfCase {
    pub settings: KtgfSettings,
    pub initial_theta: f64,
    pub granular_cfl: f64,
    /// (centre, size, Θ) of the initial hot square.
    pub hot_square: Option<([f64; 2], f64, f64)>,
}

/// A validated case, ready to run.
#[derive(Debug, Clone)]
pub struct Case {
    pub name: String,
    pub description: String,
    pub model: ModelKind,
    pub seed: u64,
    pub grid: Grid,
    pub boundaries: Boundaries,
    pub gas: GasSettings,
    pub initial: InitialSpec,
    pub dt: f64,
    pub end: f64,
    pub monitor_interval: f64,
    /// Start of the time averages, s (`None`: detected).
    pub statistics_start: Option<f64>,
    /// Simulated time between field outputs (`None`: at the end only).
    pub fields_interval: Option<f64>,
    /// Every how many parcels go into the parcel files (0: none).
    pub parcels_every: usize,
    /// Simulated time between checkpoints (`None`: at the end and on Ctrl-C only).
    pub checkpoint_interval: Option<f64>,
    /// The solids of a DDPM case.
    pub solids: Option<Solids>,
    /// The KTGF of a DDPM case (none: drag only).
    pub ktgf: Option<KtgfCase>,
    /// The case file text the case was read from (after `--set` overrides).
    pub source: String,
}

impl Case {
    /// Reads and validates a case file, applying `key=value` overrides first.
    pub fn from_file(path: &Path, overrides: &[String]) -> Result<Case, CaseError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CaseError {
            file: file.clone(),
            line: None,
            column: None,
            key: None,
            message: format!("cannot read the case file: {e}"),
        })?;
        Case::from_str(&text, &file, overrides)
    }

    /// Parses and validates case text; `file` names it in errors, or the `--set`
    /// argument where the key at fault is one an override set.
    pub fn from_str(text: &str, file: &str, overrides: &[String]) -> Result<Case, CaseError> {
        let text = apply_overrides(text, file, overrides)?;
        // The override that set `key` (or a table above it, or a key below it).
        let set_by = |key: &str| {
            overrides.iter().find(|o| {
                let k = o.split('=').next().map_or("", str::trim);
                !k.is_empty()
                    && (k == key
                        || key.starts_with(&format!("{k}."))
                        || k.starts_with(&format!("{key}.")))
            })
        };
        let err_at =
            |span: Option<std::ops::Range<usize>>, key: Option<String>, message: String| {
                if let Some(o) = key.as_deref().and_then(set_by) {
                    return CaseError {
                        file: format!("--set {o}"),
                        line: None,
                        column: None,
                        key,
                        message,
                    };
                }
                let (line, column) = span.map(|s| line_col(&text, s.start)).unzip();
                CaseError {
                    file: file.to_string(),
                    line,
                    column,
                    key,
                    message,
                }
            };
        let doc = toml_edit::Document::parse(text.as_str())
            .map_err(|e| err_at(e.span(), None, e.message().to_string()))?;
        let raw: CaseFile = toml::from_str(&text).map_err(|e| {
            let key = e.span().and_then(|s| key_path_at(doc.as_table(), s.start));
            err_at(e.span(), key, e.message().trim().to_string())
        })?;
        validate(raw, &text).map_err(|(key, message)| {
            let span = span_of(doc.as_table(), &key);
            err_at(span, Some(key), message)
        })
    }
}

// ----- Built-in cases -----------------------------------------------------------------
