//! Property-based tests of the readers of user input and of run folders: arbitrary bytes
//! and arbitrary mutations of real files fed to the case parser, the checkpoint reader
//! (and the restore of its state into a model), the `monitors.csv` reader and the
//! report's `summary.json` reader. Each must answer with a value or an error that says
//! what is wrong — never a panic, a hang or an allocation beyond the input — within a
//! bounded time. A bounded number of cases runs in `cargo test --release`.

mod common;

use ddpm::io::case::{Case, builtin};
use ddpm::io::{checkpoint, report, setup};
use ddpm::simulation::{MonitorTable, Schedule, Simulation};
use proptest::prelude::*;
use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The most a single input may take to be read or refused.
const BOUND: Duration = Duration::from_secs(5);

/// A finished short run of the small KTGF riser, made once: its folder holds a real
/// checkpoint, monitors and summary.
fn real_run() -> &'static (tempfile::TempDir, PathBuf) {
    static RUN: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    RUN.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        common::small_ktgf_run(
            &dir,
            &[
                "time.end=0.002",
                "output.statistics_start=0.0",
                "output.monitor_interval=0.0005",
            ],
        );
        (tmp, dir)
    })
}

/// A byte string changed at a few places: a byte replaced, inserted or removed.
fn mutated(original: &[u8], edits: &[(usize, u8, u8)]) -> Vec<u8> {
    let mut b = original.to_vec();
    for &(at, byte, kind) in edits {
        if b.is_empty() {
            b.push(byte);
            continue;
        }
        let k = at % b.len();
        match kind % 3 {
            0 => b[k] = byte,
            1 => b.insert(k, byte),
            _ => {
                b.remove(k);
            }
        }
    }
    b
}

/// A checkpoint file with its CRC made right again, so that the reader gets past it to
/// the header, the payload and the state.
fn with_crc(mut bytes: Vec<u8>) -> Vec<u8> {
    if bytes.len() >= 4 {
        let n = bytes.len() - 4;
        let crc = crc32fast::hash(&bytes[..n]);
        bytes[n..].copy_from_slice(&crc.to_le_bytes());
    }
    bytes
}

fn edits() -> impl Strategy<Value = Vec<(usize, u8, u8)>> {
    prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..12)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    /// Arbitrary text is a case or an error that names the file.
    #[test]
    fn the_case_parser_takes_any_text(bytes in prop::collection::vec(any::<u8>(), 0..4096)) {
        let start = Instant::now();
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = Case::from_str(&text, "fuzz.toml", &[]) {
            prop_assert!(e.to_string().starts_with("fuzz.toml"), "{e}");
            prop_assert!(!e.message.is_empty());
        }
        prop_assert!(start.elapsed() < BOUND);
    }

    /// Every shipped case changed at a few places is a case or an error with a message.
    #[test]
    fn the_case_parser_takes_any_change_of_a_shipped_case(k in 0usize..64, e in edits()) {
        let cases = builtin();
        let b = &cases[k % cases.len()];
        let start = Instant::now();
        let text = mutated(b.text.as_bytes(), &e);
        if let Err(err) = Case::from_str(&String::from_utf8_lossy(&text), b.name, &[]) {
            prop_assert!(!err.message.is_empty(), "{err}");
        }
        prop_assert!(start.elapsed() < BOUND);
    }

    /// Arbitrary bytes are no checkpoint, and the reader says why.
    #[test]
    fn the_checkpoint_reader_takes_any_bytes(bytes in prop::collection::vec(any::<u8>(), 0..4096)) {
        match checkpoint::parse(&bytes) {
            Ok(_) => prop_assert!(false, "random bytes read as a checkpoint"),
            Err(e) => prop_assert!(!e.is_empty()),
        }
    }

    /// A real checkpoint changed at a few places, its CRC made right or not: read and
    /// restored into the case's model, it is taken or refused with a message, within
    /// the bound (lengths in it cannot make the reader allocate past the file).
    #[test]
    fn a_changed_checkpoint_is_restored_or_refused(e in edits(), fix_crc in any::<bool>()) {
        let (_, dir) = real_run();
        let original = std::fs::read(dir.join("checkpoint.bin")).unwrap();
        let mut bytes = mutated(&original, &e);
        if fix_crc {
            bytes = with_crc(bytes);
        }
        let start = Instant::now();
        if let Ok((header, payload)) = checkpoint::parse(&bytes) {
            let case = Case::from_file(&dir.join("case.toml"), &[]).unwrap();
            let (model, _) = setup::model(&case);
            let mut sim = Simulation::new(model, case.dt, case.end, Schedule::EveryTime(case.monitor_interval));
            if let Err(m) = ddpm::io::writers::restore(&case, &header, &payload, &mut sim) {
                prop_assert!(!m.is_empty());
            }
        }
        prop_assert!(start.elapsed() < BOUND);
    }

    /// A real `monitors.csv` changed at a few places, or any text, is a table or an
    /// error naming its line.
    #[test]
    fn the_monitors_reader_takes_any_change(e in edits(), junk in prop::collection::vec(any::<u8>(), 0..512)) {
        let (_, dir) = real_run();
        let original = std::fs::read(dir.join("monitors.csv")).unwrap();
        for bytes in [mutated(&original, &e), junk.clone()] {
            match MonitorTable::from_csv(&String::from_utf8_lossy(&bytes)) {
                Ok(t) => prop_assert!(t.rows.iter().all(|r| r.len() == t.header.len())),
                Err(m) => prop_assert!(m.starts_with("line "), "{m}"),
            }
        }
    }
}

proptest! {
    // Each case writes a run folder's files: fewer.
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// A run folder whose `summary.json` (or `monitors.csv`) was changed at a few places
    /// is reported, or refused with the file named.
    #[test]
    fn the_report_takes_any_change_of_a_run_folder(e in edits(), which in any::<bool>()) {
        let (_, dir) = real_run();
        let tmp = tempfile::tempdir().unwrap();
        let copy = tmp.path().join("run");
        std::fs::create_dir(&copy).unwrap();
        for f in ["summary.json", "monitors.csv", "case.toml"] {
            std::fs::copy(dir.join(f), copy.join(f)).unwrap();
        }
        let name = if which { "summary.json" } else { "monitors.csv" };
        let original = std::fs::read(dir.join(name)).unwrap();
        std::fs::write(copy.join(name), mutated(&original, &e)).unwrap();
        if let Err(m) = report::load(&[&copy]) {
            prop_assert!(m.contains(name), "{m}");
        }
    }
}
