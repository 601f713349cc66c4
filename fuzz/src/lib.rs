//! The fuzz harness of `sins-core`, shared by the cargo-fuzz targets in `fuzz/fuzz_targets/` and by
//! the root crate's `tests/fuzz_regressions.rs`, which includes this file as a module (hence the
//! dependency name `sins` in `fuzz/Cargo.toml`, and no dependency here beyond `sins` and `std`).
//!
//! The contract every target checks: each input gives `Ok` or `Err(SinsError)`, never a panic, a
//! hang or an abort, and every number in an `Ok` result is finite. The step caps (`MAX_*_STEPS`)
//! live here, in the harness, not in the library: they keep each execution short, nothing more.
#![allow(clippy::missing_panics_doc, clippy::missing_errors_doc)]

use sins::io::read_flight_csv;
use sins::model::dcm_from_angles;
use sins::{
    AttitudeError, AttitudeExtraction, BodyInputs, ErrorHistory, Flight, FlightTable, Gravity, InitialAttitude,
    InitialErrors, Problem, Scenario, Segment, Segments, TriadErrors,
};
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

/// Most RK4 steps a scenario input may take before the harness skips its runs.
pub const MAX_SCENARIO_STEPS: usize = 2000;
/// Most RK4 steps a whole-run input may take before the harness skips it.
pub const MAX_RUN_STEPS: usize = 5000;
/// Steps of the run the CSV target makes over a table that parsed.
pub const CSV_RUN_STEPS: f64 = 50.0;

// ---------------------------------------------------------------------------------------------
// The checks.

/// Panics (a fuzzer finding) if any number of an `Ok` history is not finite, or if it does not
/// have `rows` rows.
pub fn assert_history_finite(what: &str, h: &ErrorHistory, rows: usize) {
    assert_eq!(h.len(), rows, "{what}: {} rows, the grid has {rows}", h.len());
    for (i, t) in h.t_s.iter().enumerate() {
        assert!(t.is_finite(), "{what}: t_s[{i}] = {t} in an Ok result");
    }
    let series = [
        ("dr_m", &h.dr_m),
        ("dv_m_s", &h.dv_m_s),
        ("dangles_rad", &h.dangles_rad),
        ("phi_rad", &h.phi_rad),
        ("r_m", &h.r_m),
        ("v_m_s", &h.v_m_s),
        ("angles_rad", &h.angles_rad),
        ("accel_m_s2", &h.accel_m_s2),
        ("rate_rad_s", &h.rate_rad_s),
    ];
    // The maxima are over every step: finite, taken at a time of the run, and at least those of
    // the rows (which are steps too).
    for k in 0..h.max_abs.len() {
        let (max, t) = (h.max_abs[k], h.max_abs_t_s[k]);
        assert!(max.is_finite() && max >= 0.0, "{what}: max_abs[{k}] = {max}");
        assert!(t >= h.t_s[0] && t <= h.t_s[rows - 1], "{what}: max_abs_t_s[{k}] = {t} outside the run");
        let of_rows = (0..rows).map(|i| h.row(i)[1 + k].abs()).fold(0.0, f64::max);
        assert!(max >= of_rows, "{what}: max_abs[{k}] = {max} below the rows' {of_rows}");
    }
    for w in &h.warnings {
        assert!(!w.is_empty(), "{what}: an empty warning");
    }
    for (name, s) in series {
        assert_eq!(s.len(), rows, "{what}: {name} has {} rows, t_s has {rows}", s.len());
        for (i, v) in s.iter().enumerate() {
            assert!(
                v.iter().all(|x| x.is_finite()),
                "{what}: {name}[{i}] = {v:?} at t = {} s in an Ok result",
                h.t_s[i]
            );
        }
    }
}

/// Runs a problem the way a user would: validate, then the linear run (8), the final state
/// only, and the exact nonlinear run. Runs longer than `max_steps` are skipped (after
/// validation). Returns whether the runs were made.
#[allow(clippy::must_use_candidate)]
pub fn check_problem(p: &Problem, max_steps: usize) -> bool {
    let grid = match p.validate() {
        Ok(grid) => grid,
        Err(e) => {
            // Every run validates first and must refuse the same way (compared as text: a NaN in
            // the error is not equal to itself).
            let e = Some(e.to_string());
            assert_eq!(p.run_linear().err().map(|e| e.to_string()), e, "run_linear disagrees with validate");
            assert_eq!(p.run_nonlinear().err().map(|e| e.to_string()), e, "run_nonlinear disagrees with validate");
            return false;
        }
    };
    if grid.steps > max_steps {
        return false;
    }
    let _ = p.warnings();
    let rows = grid.output_rows();
    let linear = p.run_linear();
    if let Ok(h) = &linear {
        assert_history_finite("run_linear", h, rows);
    }
    // One loop serves both: they succeed or fail together, with the same error.
    match (&linear, p.final_linear_state()) {
        (Ok(h), Ok((nominal, e))) => {
            let last = h.len() - 1;
            assert_eq!(
                (h.dr_m[last], h.dv_m_s[last], h.r_m[last]),
                (e.dr_m, e.dv_m_s, nominal.r_m),
                "final state differs"
            );
        }
        (Err(a), Err(b)) => {
            assert_eq!(a.to_string(), b.to_string(), "run_linear and final_linear_state fail differently");
        }
        (a, b) => panic!("run_linear gave {:?} but final_linear_state gave {:?}", a.as_ref().err(), b.err()),
    }
    let nonlinear = p.run_nonlinear();
    if let Ok(h) = &nonlinear {
        assert_history_finite("run_nonlinear", h, rows);
    }
    check_batch_engine(p, &linear, &nonlinear);
    true
}

/// The batch engine on the problem's own sensor errors, one row, every SIMD path: a row it
/// answers is the single run bit for bit (and the single run succeeds); a row it leaves is the
/// scalar path's to judge.
/// One batch run into the four outputs of its rows.
type BatchRun<'a> = Box<dyn Fn(sins::batch::BatchOut<'_>, &mut [bool]) -> sins::Result<()> + 'a>;

fn check_batch_engine(p: &Problem, linear: &sins::Result<ErrorHistory>, nonlinear: &sins::Result<ErrorHistory>) {
    use sins::batch::{BatchOut, ExactBatch, LinearBatch, SimdPath};
    // The four outputs of one row on `path`, or None where the engine leaves the row (or the
    // problem) to the scalar path.
    let one_row = |path: SimdPath, exact: bool| -> Option<[Vec<f64>; 4]> {
        let params = p.sensor_parameters();
        let (times, run): (usize, BatchRun<'_>) = if exact {
            let b = ExactBatch::new(p, false).ok()?;
            (b.times(), Box::new(move |out, c| b.run(path, &params, out, c, None)))
        } else {
            let b = LinearBatch::new(p, false).ok()?;
            (b.times(), Box::new(move |out, c| b.run(path, &params, out, c, None)))
        };
        let mut o: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; 3 * times]);
        let mut computed = [false];
        let [dr, dv, dangles, phi] = &mut o;
        run(BatchOut { dr, dv, dangles, phi }, &mut computed).unwrap_or_else(|e| panic!("the batch fails: {e}"));
        computed[0].then_some(o)
    };
    for path in SimdPath::supported() {
        for (exact, reference) in [(false, linear), (true, nonlinear)] {
            let Some(o) = one_row(path, exact) else { continue };
            let h = reference.as_ref().unwrap_or_else(|e| panic!("the batch answers a row whose run fails: {e}"));
            for (values, series) in o.iter().zip([&h.dr_m, &h.dv_m_s, &h.dangles_rad, &h.phi_rad]) {
                let want: Vec<u64> = series.iter().flat_map(|v| v.iter().map(|x| x.to_bits())).collect();
                let got: Vec<u64> = values.iter().map(|x| x.to_bits()).collect();
                assert_eq!(got, want, "the batch (exact: {exact}, {}) differs from the run", path.name());
            }
        }
    }
}

/// An empty folder that relative CSV paths of fuzzed scenarios resolve into, so that a scenario
/// never reads a real file (a fuzzed `csv = "/dev/zero"` would read forever).
fn empty_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sins-fuzz-empty-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    dir
}

/// How a format writes and reads a scenario, and whether its numbers survive the round trip
/// exactly (TOML's do; `serde_json`'s default float parser is not correctly rounded, see
/// `docs/FUZZING.md`).
struct Format {
    write: fn(&Scenario) -> sins::Result<String>,
    read: fn(&str) -> sins::Result<Scenario>,
    exact: bool,
}

/// A parsed scenario: serialise and re-parse it, then convert it and run it.
fn check_scenario(mut s: Scenario, format: &Format) {
    // Round trip: the text the scenario writes reads back (and writes the same text again).
    if let Ok(text) = (format.write)(&s) {
        let back =
            (format.read)(&text).unwrap_or_else(|e| panic!("a written scenario does not read back: {e}\n{text}"));
        if format.exact {
            assert_eq!(
                (format.write)(&back).ok().as_deref(),
                Some(text.as_str()),
                "the round trip changes the scenario"
            );
        }
    }
    if let Some(csv) = &s.flight.csv {
        if !csv.components().all(|c| matches!(c, Component::Normal(_))) {
            return;
        }
        s.base_dir = Some(empty_dir());
    }
    if let Ok(p) = s.to_problem() {
        check_problem(&p, MAX_SCENARIO_STEPS);
    }
}

/// Target `scenario_toml`: bytes -> str -> [`Scenario::from_toml_str`] -> problem -> runs.
pub fn scenario_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(s) = Scenario::from_toml_str(text) {
        check_scenario(s, &Format { write: Scenario::to_toml_string, read: Scenario::from_toml_str, exact: true });
    }
}

/// Target `scenario_json`: bytes -> str -> [`Scenario::from_json_str`] -> problem -> runs.
pub fn scenario_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(s) = Scenario::from_json_str(text) {
        check_scenario(s, &Format { write: Scenario::to_json_string, read: Scenario::from_json_str, exact: false });
    }
}

/// The per-process scratch file of the CSV target: in `/dev/shm` (memory) where there is one,
/// since a write to a disk-backed `/tmp` can cost a millisecond, a hundred executions' worth.
fn csv_path() -> PathBuf {
    let shm = Path::new("/dev/shm");
    let dir = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() };
    dir.join(format!("sins-fuzz-flight-{}.csv", std::process::id()))
}

/// Target `flight_csv`: bytes written to a scratch file -> [`read_flight_csv`]; a table that
/// parses is then flown over its whole span in [`CSV_RUN_STEPS`] steps with unit sensor errors.
pub fn flight_csv(data: &[u8]) {
    let path = csv_path();
    std::fs::write(&path, data).expect("the scratch file is writable");
    flight_csv_at(&path);
}

/// The CSV target on a file that is already written.
pub fn flight_csv_at(path: &Path) {
    let Ok(table) = read_flight_csv(path) else { return };
    assert!(table.len() >= 2, "a table with {} samples was accepted", table.len());
    let flight = Flight::Table(table);
    let span = flight.end_s() - flight.start_s();
    let mut p = Problem::new(flight, span, span / CSV_RUN_STEPS);
    p.gravity = Gravity::OFF;
    p.accelerometer = TriadErrors::accelerometer([0.01; 3], [0.01; 3], [1.0; 6]);
    p.gyro = TriadErrors::gyro([1.0; 3], [0.01; 3], [1.0; 6]);
    check_problem(&p, 2 * MAX_SCENARIO_STEPS);
}

// ---------------------------------------------------------------------------------------------
// The whole-run case: every number of a `Problem`, built directly (no parsing, no unit
// conversion). The fuzz target fills it from `arbitrary`; the regression test reads it from text.

/// The nominal flight of a [`RunCase`].
#[derive(Debug, Clone, PartialEq)]
pub enum CaseFlight {
    /// Segments: `[duration_s, ax, ay, az, wx, wy, wz]` each.
    Segments(Vec<[f64; 7]>),
    /// Table rows: `[t_s, ax, ay, az, wx, wy, wz]` each.
    Table(Vec<[f64; 7]>),
}

/// The nominal initial attitude of a [`RunCase`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CaseAttitude {
    /// `[psi, theta, gamma]`, rad.
    Angles([f64; 3]),
    /// A DCM by rows.
    Dcm([f64; 9]),
}

/// Every input of one run, in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct RunCase {
    pub step_s: f64,
    pub duration_s: f64,
    pub output_every: usize,
    pub projected: bool,
    pub mu_m3_s2: f64,
    pub earth_center_m: [f64; 3],
    /// J2's polar axis, or `None` for the point mass.
    pub j2_polar_axis: Option<[f64; 3]>,
    pub position_m: [f64; 3],
    pub velocity_m_s: [f64; 3],
    pub attitude: CaseAttitude,
    pub d_position_m: [f64; 3],
    pub d_velocity_m_s: [f64; 3],
    /// `true`: `d_attitude` is a rotation vector phi0; `false`: angle errors.
    pub d_attitude_rotation: bool,
    pub d_attitude: [f64; 3],
    /// `[b (3), k (3), phi1..phi6]`, m/s^2 and rad.
    pub accelerometer: [f64; 12],
    /// `[b (3), k (3), phi1..phi6]`, rad/s and rad.
    pub gyro: [f64; 12],
    pub flight: CaseFlight,
}

fn inputs(row: &[f64; 7]) -> BodyInputs {
    BodyInputs { accel_m_s2: [row[1], row[2], row[3]].into(), rate_rad_s: [row[4], row[5], row[6]].into() }
}

fn triad(p: &[f64; 12]) -> TriadErrors {
    TriadErrors {
        bias: [p[0], p[1], p[2]].into(),
        scale: [p[3], p[4], p[5]].into(),
        nonorthogonality_rad: [p[6], p[7], p[8], p[9], p[10], p[11]],
    }
}

impl RunCase {
    /// The problem, or the library's error for a flight it refuses to build.
    pub fn to_problem(&self) -> sins::Result<Problem> {
        let flight = match &self.flight {
            CaseFlight::Segments(rows) => Flight::Segments(Segments::new(
                &rows.iter().map(|r| Segment { duration_s: r[0], inputs: inputs(r) }).collect::<Vec<_>>(),
            )?),
            CaseFlight::Table(rows) => {
                let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
                let a: Vec<[f64; 3]> = rows.iter().map(|r| [r[1], r[2], r[3]]).collect();
                let w: Vec<[f64; 3]> = rows.iter().map(|r| [r[4], r[5], r[6]]).collect();
                Flight::Table(FlightTable::new(&t, &a, &w)?)
            }
        };
        let mut p = Problem::new(flight, self.duration_s, self.step_s);
        p.output_every = self.output_every;
        p.attitude_extraction =
            if self.projected { AttitudeExtraction::Projected } else { AttitudeExtraction::Article };
        p.gravity =
            Gravity { mu_m3_s2: self.mu_m3_s2, earth_center_m: self.earth_center_m.into(), ..Gravity::default() };
        if let Some(axis) = self.j2_polar_axis {
            p.gravity = p.gravity.with_j2(axis.into());
        }
        p.position_m = self.position_m.into();
        p.velocity_m_s = self.velocity_m_s.into();
        p.attitude = match self.attitude {
            CaseAttitude::Angles(a) => InitialAttitude::Angles(a.into()),
            CaseAttitude::Dcm(m) => {
                // By index, so that this file needs no `nalgebra` dependency.
                let mut a = dcm_from_angles(&[0.0; 3].into());
                for i in 0..3 {
                    for j in 0..3 {
                        a[(i, j)] = m[3 * i + j];
                    }
                }
                InitialAttitude::Dcm(a)
            }
        };
        let d = self.d_attitude.into();
        p.initial_errors = InitialErrors {
            position_m: self.d_position_m.into(),
            velocity_m_s: self.d_velocity_m_s.into(),
            attitude: if self.d_attitude_rotation { AttitudeError::Rotation(d) } else { AttitudeError::Angles(d) },
        };
        p.accelerometer = triad(&self.accelerometer);
        p.gyro = triad(&self.gyro);
        Ok(p)
    }

    /// The case as text: one `key values...` line per field, numbers in Rust's shortest
    /// round-trip form (`NaN`, `inf` included), so that [`RunCase::from_text`] restores it exactly.
    #[must_use]
    pub fn to_text(&self) -> String {
        fn line(out: &mut String, key: &str, values: &[f64]) {
            out.push_str(key);
            for v in values {
                let _ = write!(out, " {v:?}");
            }
            out.push('\n');
        }
        let mut out = String::new();
        line(&mut out, "step_s", &[self.step_s]);
        line(&mut out, "duration_s", &[self.duration_s]);
        let _ = writeln!(out, "output_every {}", self.output_every);
        let _ = writeln!(out, "extraction {}", if self.projected { "projected" } else { "article" });
        line(&mut out, "mu_m3_s2", &[self.mu_m3_s2]);
        line(&mut out, "earth_center_m", &self.earth_center_m);
        if let Some(axis) = &self.j2_polar_axis {
            line(&mut out, "j2_polar_axis", axis);
        }
        line(&mut out, "position_m", &self.position_m);
        line(&mut out, "velocity_m_s", &self.velocity_m_s);
        match &self.attitude {
            CaseAttitude::Angles(a) => line(&mut out, "attitude_angles_rad", a),
            CaseAttitude::Dcm(m) => line(&mut out, "attitude_dcm", m),
        }
        line(&mut out, "d_position_m", &self.d_position_m);
        line(&mut out, "d_velocity_m_s", &self.d_velocity_m_s);
        let key = if self.d_attitude_rotation { "d_attitude_rotation_rad" } else { "d_attitude_angles_rad" };
        line(&mut out, key, &self.d_attitude);
        line(&mut out, "accelerometer", &self.accelerometer);
        line(&mut out, "gyro", &self.gyro);
        let (key, rows) = match &self.flight {
            CaseFlight::Segments(rows) => ("segment", rows),
            CaseFlight::Table(rows) => ("sample", rows),
        };
        if rows.is_empty() {
            let _ = writeln!(out, "{key}s none");
        }
        for r in rows {
            line(&mut out, key, r);
        }
        out
    }

    /// Reads [`RunCase::to_text`]; `#` starts a comment.
    pub fn from_text(text: &str) -> Result<Self, String> {
        fn nums<const N: usize>(key: &str, rest: &[&str]) -> Result<[f64; N], String> {
            if rest.len() != N {
                return Err(format!("{key}: {} values, expected {N}", rest.len()));
            }
            let mut out = [0.0; N];
            for (o, s) in out.iter_mut().zip(rest) {
                *o = s.parse().map_err(|_| format!("{key}: {s:?} is not a number"))?;
            }
            Ok(out)
        }
        let mut c = RunCase {
            step_s: 0.0,
            duration_s: 0.0,
            output_every: 1,
            projected: false,
            mu_m3_s2: 0.0,
            earth_center_m: [0.0; 3],
            j2_polar_axis: None,
            position_m: [0.0; 3],
            velocity_m_s: [0.0; 3],
            attitude: CaseAttitude::Angles([0.0; 3]),
            d_position_m: [0.0; 3],
            d_velocity_m_s: [0.0; 3],
            d_attitude_rotation: false,
            d_attitude: [0.0; 3],
            accelerometer: [0.0; 12],
            gyro: [0.0; 12],
            flight: CaseFlight::Segments(Vec::new()),
        };
        let (mut segments, mut samples) = (Vec::new(), Vec::new());
        let mut table = false;
        for raw in text.lines() {
            let words: Vec<&str> = raw.split('#').next().unwrap_or("").split_whitespace().collect();
            let Some((&key, rest)) = words.split_first() else { continue };
            match key {
                "step_s" => c.step_s = nums::<1>(key, rest)?[0],
                "duration_s" => c.duration_s = nums::<1>(key, rest)?[0],
                "output_every" => {
                    c.output_every = rest.first().and_then(|s| s.parse().ok()).ok_or("output_every: not an integer")?;
                }
                "extraction" => c.projected = rest == ["projected"],
                "mu_m3_s2" => c.mu_m3_s2 = nums::<1>(key, rest)?[0],
                "earth_center_m" => c.earth_center_m = nums(key, rest)?,
                "j2_polar_axis" => c.j2_polar_axis = Some(nums(key, rest)?),
                "position_m" => c.position_m = nums(key, rest)?,
                "velocity_m_s" => c.velocity_m_s = nums(key, rest)?,
                "attitude_angles_rad" => c.attitude = CaseAttitude::Angles(nums(key, rest)?),
                "attitude_dcm" => c.attitude = CaseAttitude::Dcm(nums(key, rest)?),
                "d_position_m" => c.d_position_m = nums(key, rest)?,
                "d_velocity_m_s" => c.d_velocity_m_s = nums(key, rest)?,
                "d_attitude_angles_rad" | "d_attitude_rotation_rad" => {
                    c.d_attitude_rotation = key == "d_attitude_rotation_rad";
                    c.d_attitude = nums(key, rest)?;
                }
                "accelerometer" => c.accelerometer = nums(key, rest)?,
                "gyro" => c.gyro = nums(key, rest)?,
                "segment" => segments.push(nums(key, rest)?),
                "sample" => samples.push(nums(key, rest)?),
                "segments" => {}
                "samples" => table = true,
                other => return Err(format!("unknown key {other:?}")),
            }
        }
        c.flight =
            if table || !samples.is_empty() { CaseFlight::Table(samples) } else { CaseFlight::Segments(segments) };
        Ok(c)
    }
}

/// Target `whole_run`: the case's problem, validated and run (at most [`MAX_RUN_STEPS`] steps).
pub fn whole_run(case: &RunCase) {
    if let Ok(p) = case.to_problem() {
        check_problem(&p, MAX_RUN_STEPS);
    }
}

/// A proper rotation from angles, for the fuzz target's "valid DCM" choice, by rows.
#[must_use]
pub fn dcm_rows_from_angles(angles_rad: [f64; 3]) -> [f64; 9] {
    let a = dcm_from_angles(&angles_rad.into());
    [a[(0, 0)], a[(0, 1)], a[(0, 2)], a[(1, 0)], a[(1, 1)], a[(1, 2)], a[(2, 0)], a[(2, 1)], a[(2, 2)]]
}
