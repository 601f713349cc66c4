//! Every input that made a fuzz target fail, replayed through the same harness (`fuzz/src/lib.rs`,
//! included here as a module), so that CI checks them without fuzzing. See docs/FUZZING.md.
//!
//! `fuzz/regressions/<target>/` holds the inputs: raw bytes for `scenario_toml`, `scenario_json` and
//! `flight_csv`; for `whole_run` the decoded case as text (`*.case`, the form of
//! `RunCase::to_text`; the raw libFuzzer input beside it as `*.bin` replays only under
//! `cargo fuzz run`, since decoding it needs the `arbitrary` crate). The seeds in `fuzz/seeds/`
//! are replayed too: each is a valid input that must stay valid.
//!
//! `fuzz/open/<target>/` holds findings whose fix is proposed but not yet in the core
//! (docs/FUZZING.md, "Open"); `open_findings` replays them and is ignored until then: when the
//! fix lands, move the files to `fuzz/regressions/` and the test stays green.
#[allow(dead_code, unreachable_pub)]
#[path = "../fuzz/src/lib.rs"]
mod harness;

use std::path::{Path, PathBuf};

fn files(dir: &str, extension: Option<&str>) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    if !dir.exists() {
        return Vec::new();
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.is_file() && extension.is_none_or(|x| p.extension().is_some_and(|e| e == x)))
        .collect();
    out.sort();
    out
}

/// Replays each file of `dirs` through `check`, naming the file of the first failure.
fn replay(dirs: &[&str], extension: Option<&str>, check: impl Fn(&Path)) -> usize {
    let mut count = 0;
    for dir in dirs {
        for path in files(dir, extension) {
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(&path)));
            assert!(outcome.is_ok(), "{} fails its fuzz target again", path.display());
            count += 1;
        }
    }
    count
}

fn bytes(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn scenario_toml_inputs() {
    let n = replay(&["fuzz/regressions/scenario_toml", "fuzz/seeds/scenario_toml"], None, |p| {
        harness::scenario_toml(&bytes(p));
    });
    assert!(n > 0);
}

#[test]
fn scenario_json_inputs() {
    let n = replay(&["fuzz/regressions/scenario_json", "fuzz/seeds/scenario_json"], None, |p| {
        harness::scenario_json(&bytes(p));
    });
    assert!(n > 0);
}

#[test]
fn flight_csv_inputs() {
    // The harness reads the file where it is (the fuzz target writes its bytes to a scratch file
    // first; the reader is the same).
    let n = replay(&["fuzz/regressions/flight_csv", "fuzz/seeds/flight_csv"], None, harness::flight_csv_at);
    assert!(n > 0);
}

fn whole_run_case(p: &Path) {
    let text = String::from_utf8(bytes(p)).expect("a case is text");
    let case = harness::RunCase::from_text(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let again = harness::RunCase::from_text(&case.to_text()).expect("the text form reads back");
    assert_eq!(again.to_text(), case.to_text(), "the text form round-trips");
    harness::whole_run(&case);
}

#[test]
fn whole_run_cases() {
    assert!(replay(&["fuzz/regressions/whole_run"], Some("case"), whole_run_case) > 0);
}

#[test]
#[ignore = "open findings: the fix is proposed in docs/FUZZING.md, not yet applied to sins-core"]
fn open_findings() {
    let dir = |t: &str| format!("fuzz/open/{t}");
    let mut n = replay(&[&dir("scenario_toml")], None, |p| harness::scenario_toml(&bytes(p)));
    n += replay(&[&dir("scenario_json")], None, |p| harness::scenario_json(&bytes(p)));
    n += replay(&[&dir("flight_csv")], None, harness::flight_csv_at);
    n += replay(&[&dir("whole_run")], Some("case"), whole_run_case);
    println!("{n} open finding(s) replayed");
}
