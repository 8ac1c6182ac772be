//! Replays the fuzz corpus (`fuzz/corpus/<target>/`) and the crash inputs fixed since
//! (`fuzz/regressions/<target>/`) through the same entry functions the fuzz targets call
//! (`bt_builder::fuzzing`), and reads a generated 1 MB input of every shape in `support::big_inputs` whole
//! (no panic, no hang). How the time grows with the size is measured by the `linear` benchmark
//! (`cargo bench --bench linear`), not by a timed test. No new fuzzing happens here; `fuzz/run.sh` does that.

use bt_builder::fuzzing;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file())
            .collect(),
        Err(_) => Vec::new(),
    };
    out.sort();
    out
}

/// Runs every file of `dir` through `entry`; returns how many ran and the failures (file and panic message).
fn replay(dir: &Path, entry: fn(&[u8])) -> (usize, Vec<String>) {
    let mut failures = Vec::new();
    let files = files_in(dir);
    for f in &files {
        let data = std::fs::read(f).unwrap();
        if let Err(e) = catch_unwind(AssertUnwindSafe(|| entry(&data))) {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failures.push(format!("{}: {msg}", f.display()));
        }
    }
    (files.len(), failures)
}

#[test]
fn every_corpus_file_and_fixed_crash_runs_without_a_panic() {
    let mut failures = Vec::new();
    let mut report = Vec::new();
    for (name, entry) in fuzzing::TARGETS {
        let (corpus, f1) = replay(&fuzz_dir().join("corpus").join(name), entry);
        let (fixed, f2) = replay(&fuzz_dir().join("regressions").join(name), entry);
        assert!(corpus > 0, "fuzz/corpus/{name} is empty or missing");
        report.push(format!(
            "{name}: {corpus} corpus files, {fixed} fixed crashes"
        ));
        failures.extend(f1);
        failures.extend(f2);
    }
    eprintln!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_fuzz_target_has_a_corpus_and_a_target_file() {
    let targets = std::fs::read_to_string(fuzz_dir().join("Cargo.toml")).unwrap();
    for (name, _) in fuzzing::TARGETS {
        let src = fuzz_dir().join("fuzz_targets").join(format!("{name}.rs"));
        let text =
            std::fs::read_to_string(&src).unwrap_or_else(|e| panic!("{}: {e}", src.display()));
        assert!(
            text.contains(&format!("bt_builder::fuzzing::{name}(data)")),
            "{} does not call fuzzing::{name}",
            src.display()
        );
        assert!(
            targets.contains(&format!("name = \"{name}\"")),
            "fuzz/Cargo.toml has no [[bin]] {name}"
        );
    }
}

#[test]
fn every_generated_1mb_input_is_read_whole_without_a_panic() {
    use super::support::big_inputs::{all_shapes, BIG};
    for s in all_shapes() {
        let big = (s.make)(BIG);
        assert!(
            (s.accepted)(&big),
            "{}: the generated input is not read as intended",
            s.name
        );
        (s.entry)(big.as_bytes());
    }
}
