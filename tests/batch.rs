//! The batch engine (`sins::batch`) against the scalar reference: every SIMD path this processor
//! supports, for the linear model and the exact error, full histories and final values, equals
//! one `run_linear` / `run_nonlinear` per row to 1e-13 of the row's largest value, and all paths
//! give the same bits. Rows the engine cannot answer are left to the scalar path, which names what
//! is wrong.
mod common;

use common::tumbling_flight;
use nalgebra::Vector3;
use sins::batch::{BatchOut, ExactBatch, LinearBatch, SimdPath, SuperposedBatch};
use sins::run::SENSOR_PARAMETERS;
use sins::{AttitudeError, AttitudeExtraction, ErrorHistory, Gravity, Problem};

/// A small deterministic generator (`SplitMix64`), so the rows are the same on every run.
struct SplitMix(u64);

impl SplitMix {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) as f64 / u64::MAX as f64
    }
}

/// `rows` rows of sensor errors: each entry uniform in +-2 times the article's size of it.
fn random_rows(rows: usize, seed: u64) -> Vec<f64> {
    let article = sins::article::article_example().to_problem().expect("valid").sensor_parameters();
    let mut rng = SplitMix(seed);
    (0..rows).flat_map(|_| article.map(|v| v * 2.0 * (2.0 * rng.uniform() - 1.0)).to_vec()).collect::<Vec<_>>()
}

fn article() -> Problem {
    sins::article::article_example().to_problem().expect("the embedded example is valid")
}

/// A smooth tumbling flight with a rotation-vector initial error, projected angle extraction and
/// an output every 7 steps (the last step shorter).
fn tumbling() -> Problem {
    let mut p = Problem::new(tumbling_flight(), 40.05, 0.02);
    p.output_every = 7;
    p.position_m = Vector3::new(1000.0, 5000.0, -300.0);
    p.velocity_m_s = Vector3::new(200.0, 50.0, 10.0);
    p.initial_errors.position_m = Vector3::new(3.0, -2.0, 1.0);
    p.initial_errors.velocity_m_s = Vector3::new(0.1, 0.2, -0.3);
    p.initial_errors.attitude = AttitudeError::Rotation(Vector3::new(1e-3, -2e-3, 5e-4));
    p.attitude_extraction = AttitudeExtraction::Projected;
    p
}

fn without_gravity() -> Problem {
    let mut p = article();
    p.gravity = Gravity::OFF;
    p.output_every = 1;
    p
}

/// A launch from a site under J2: half a minute on the pad, then a climb with a turn.
fn launch_j2() -> Problem {
    let text = "duration_s = 40.0\nstep_s = 0.02\noutput_every = 5\n[gravity]\nmodel = \"j2\"\n\
                [launch]\nlatitude_deg = 45.9\nlongitude_deg = 63.3\nazimuth_deg = 65.0\n\
                [initial]\nattitude_deg = [0.0, 88.0, 0.0]\n\
                [initial_errors]\nposition_m = [1.0, 2.0, 3.0]\nattitude_deg = [0.05, 0.01, 0.01]\n\
                [[flight.segment]]\nduration_s = 30.0\nhold = true\n\
                [[flight.segment]]\nduration_s = 10.0\naccel_m_s2 = [25.0, 0.0, 0.0]\nrate_deg_s = [0.0, 0.0, -0.35]\n";
    sins::Scenario::from_toml_str(text).expect("valid").to_problem().expect("valid")
}

/// The flights every path is compared on.
fn flights() -> [(&'static str, Problem); 4] {
    [
        ("article", article()),
        ("tumbling", tumbling()),
        ("no gravity", without_gravity()),
        ("launch site, J2", launch_j2()),
    ]
}

/// The four outputs of a batch, row-major.
struct Outputs {
    dr: Vec<f64>,
    dv: Vec<f64>,
    dangles: Vec<f64>,
    phi: Vec<f64>,
    computed: Vec<bool>,
}

impl Outputs {
    fn new(rows: usize, times: usize) -> Self {
        let n = rows * times * 3;
        Self {
            dr: vec![0.0; n],
            dv: vec![0.0; n],
            dangles: vec![0.0; n],
            phi: vec![0.0; n],
            computed: vec![false; rows],
        }
    }

    fn out(&mut self) -> BatchOut<'_> {
        BatchOut { dr: &mut self.dr, dv: &mut self.dv, dangles: &mut self.dangles, phi: &mut self.phi }
    }

    fn series(values: &[f64], row: usize, times: usize) -> Vec<Vector3<f64>> {
        values[row * times * 3..(row + 1) * times * 3].chunks_exact(3).map(Vector3::from_column_slice).collect()
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Method {
    Linear,
    Superposed,
    Exact,
}

fn run_batch(method: Method, base: &Problem, final_only: bool, path: SimdPath, params: &[f64]) -> (Outputs, usize) {
    let rows = params.len() / SENSOR_PARAMETERS;
    match method {
        Method::Linear => {
            let batch = LinearBatch::new(base, final_only).expect("a valid base");
            let mut o = Outputs::new(rows, batch.times());
            let mut computed = vec![false; rows];
            batch.run(path, params, o.out(), &mut computed, None).expect("runs");
            o.computed = computed;
            (o, batch.times())
        }
        Method::Superposed => {
            assert!(final_only, "superposition gives final values");
            let batch = SuperposedBatch::new(base).expect("a valid base");
            let mut o = Outputs::new(rows, batch.times());
            let mut computed = vec![false; rows];
            batch.run(path, params, o.out(), &mut computed).expect("runs");
            o.computed = computed;
            (o, batch.times())
        }
        Method::Exact => {
            let batch = ExactBatch::new(base, final_only).expect("a valid base");
            let mut o = Outputs::new(rows, batch.times());
            let mut computed = vec![false; rows];
            batch.run(path, params, o.out(), &mut computed, None).expect("runs");
            o.computed = computed;
            (o, batch.times())
        }
    }
}

fn scalar(method: Method, base: &Problem, row: &[f64]) -> sins::Result<ErrorHistory> {
    let p = base.with_sensor_parameters(row.try_into().expect("a row"))?;
    match method {
        Method::Linear | Method::Superposed => p.run_linear(),
        Method::Exact => p.run_nonlinear(),
    }
}

/// Largest |a - b| over a row's series, divided by the largest |b| (a vector norm).
fn relative(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    let scale = b.iter().map(nalgebra::Matrix::norm).fold(0.0, f64::max);
    let worst = a.iter().zip(b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    if scale == 0.0 {
        worst
    } else {
        worst / scale
    }
}

/// The batch of every supported path against one scalar run per row; returns the worst relative
/// difference over rows and outputs.
fn compare(method: Method, base: &Problem, final_only: bool, rows: usize, seed: u64) -> f64 {
    let params = random_rows(rows, seed);
    let paths = SimdPath::supported();
    let (first, times) = run_batch(method, base, final_only, paths[0], &params);
    assert!(first.computed.iter().all(|&c| c), "every row is answered");
    let mut worst: f64 = 0.0;
    for (row, p) in params.chunks_exact(SENSOR_PARAMETERS).enumerate() {
        let h = scalar(method, base, p).expect("the scalar run succeeds");
        let skip = if final_only { h.len() - 1 } else { 0 };
        assert_eq!(h.len() - skip, times);
        for (values, reference) in
            [(&first.dr, &h.dr_m), (&first.dv, &h.dv_m_s), (&first.dangles, &h.dangles_rad), (&first.phi, &h.phi_rad)]
        {
            worst = worst.max(relative(&Outputs::series(values, row, times), &reference[skip..]));
        }
    }
    for &path in &paths[1..] {
        let (other, _) = run_batch(method, base, final_only, path, &params);
        assert_eq!(other.computed, first.computed);
        for (a, b) in
            [(&other.dr, &first.dr), (&other.dv, &first.dv), (&other.dangles, &first.dangles), (&other.phi, &first.phi)]
        {
            assert!(
                a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{} differs from {}",
                path.name(),
                paths[0].name()
            );
        }
    }
    worst
}

#[test]
fn the_baseline_path_is_always_supported() {
    let paths = SimdPath::supported();
    assert_eq!(paths.last(), Some(&SimdPath::Baseline));
    assert_eq!(SimdPath::detected(), paths[0]);
    eprintln!("supported paths: {:?}", paths.iter().map(|p| p.name()).collect::<Vec<_>>());
}

#[test]
fn linear_batch_equals_run_linear_on_every_path() {
    for (name, base) in flights() {
        for final_only in [false, true] {
            let worst = compare(Method::Linear, &base, final_only, 70, 7);
            eprintln!("linear, {name}, final_only = {final_only}: worst relative difference {worst:.2e}");
            // The scalar code's operations in its order, without FMA: the same bits.
            assert!(worst == 0.0, "{name}: {worst:e}");
        }
    }
}

#[test]
fn superposed_sensitivities_equal_run_linear_to_rounding() {
    // S p sums 24 columns integrated apart: the rounding is not a run's, the bound is looser.
    for (name, base) in flights() {
        let worst = compare(Method::Superposed, &base, true, 13, 7);
        eprintln!("superposed, {name}: worst relative difference {worst:.2e}");
        assert!(worst < 2e-12, "{name}: {worst:e}");
    }
    // Without sensor errors a row is the run itself, to the bit.
    let base = tumbling();
    let (o, _) = run_batch(Method::Superposed, &base, true, SimdPath::detected(), &[0.0; SENSOR_PARAMETERS]);
    let h = base.run_linear().expect("runs");
    let last = h.len() - 1;
    assert_eq!([o.dr[0], o.dr[1], o.dr[2]], [h.dr_m[last].x, h.dr_m[last].y, h.dr_m[last].z]);
    assert_eq!(
        [o.dangles[0], o.dangles[1], o.dangles[2]],
        [h.dangles_rad[last].x, h.dangles_rad[last].y, h.dangles_rad[last].z]
    );
}

#[test]
fn exact_batch_equals_run_nonlinear_on_every_path() {
    for (name, base) in flights() {
        for final_only in [false, true] {
            let worst = compare(Method::Exact, &base, final_only, 67, 3);
            eprintln!("exact, {name}, final_only = {final_only}: worst relative difference {worst:.2e}");
            // The scalar code's operations in its order, without FMA: the same bits.
            assert!(worst == 0.0, "{name}: {worst:e}");
        }
    }
}

#[test]
fn rows_the_engine_cannot_answer_are_left_to_the_scalar_path() {
    let base = article();
    let mut params = random_rows(6, 11);
    params[SENSOR_PARAMETERS + 1] = f64::NAN; // row 1: not finite
    params[2 * SENSOR_PARAMETERS + 3] = 1e4; // row 2: accelerometer scale beyond any sensor
    params[4 * SENSOR_PARAMETERS + 12] = 1e5; // row 4: gyro bias 1e5 rad/s, the exact DCM drifts away
    for method in [Method::Linear, Method::Superposed, Method::Exact] {
        for &path in &SimdPath::supported() {
            let (o, _) = run_batch(method, &base, true, path, &params);
            for (row, p) in params.chunks_exact(SENSOR_PARAMETERS).enumerate() {
                let reference = scalar(method, &base, p);
                if o.computed[row] {
                    assert!(reference.is_ok(), "row {row} answered but the scalar run fails");
                } else {
                    // The scalar run gives the message: what is wrong, and where.
                    let message = reference.expect_err("a row left to the scalar path fails there").to_string();
                    eprintln!("row {row}: {message}");
                }
            }
            assert_eq!(o.computed[..4], [true, false, false, true]);
            assert!(o.computed[5]);
            // The linear model has no DCM to drift: only the exact error fails there.
            assert_eq!(o.computed[4], method != Method::Exact, "row 4");
        }
    }
}

#[test]
fn an_exact_batch_stops_when_cancelled() {
    let batch = ExactBatch::new(&article(), true).expect("valid");
    let params = random_rows(4, 1);
    let mut o = Outputs::new(4, 1);
    let cancel = std::sync::atomic::AtomicBool::new(true);
    let mut computed = vec![false; 4];
    let e = batch.run(SimdPath::Baseline, &params, o.out(), &mut computed, Some(&cancel)).expect_err("cancelled");
    assert!(matches!(e, sins::SinsError::Cancelled { .. }), "{e}");
}

#[test]
fn mismatched_outputs_are_refused() {
    let batch = SuperposedBatch::new(&article()).expect("valid");
    let params = random_rows(3, 1);
    let mut o = Outputs::new(2, 1);
    let mut computed = vec![false; 3];
    assert!(batch.run(SimdPath::Baseline, &params, o.out(), &mut computed).is_err());
}

#[test]
fn the_exact_error_monte_carlo_in_lanes_equals_one_run_per_sample() {
    use sins::analysis::{draw_samples, exact_monte_carlo, MonteCarloOptions, OutputRows};
    use sins::model::NoiseModel;
    let text = "duration_s = 30.0\nstep_s = 0.05\noutput_every = 7\n[initial]\nattitude_deg = [10.0, 60.0, -20.0]\n\
        [flight]\n[[flight.segment]]\nduration_s = 30.0\naccel_m_s2 = [20.0, 1.0, -2.0]\nrate_deg_s = [3.0, -2.0, 5.0]\n\
        [uncertainty]\ndistribution = \"normal\"\n[uncertainty.gyro]\nbias_deg_h = [1.0, 2.0, 3.0]\nscale = [1e-3, 1e-3, 1e-3]\n\
        [uncertainty.accelerometer]\nbias_m_s2 = [0.01, 0.01, 0.01]\n[uncertainty.initial_errors]\nposition_m = [10.0, 10.0, 10.0]\n\
        attitude_deg = [0.1, 0.1, 0.1]\n";
    let s = sins::Scenario::from_toml_str(text).expect("valid");
    let problem = s.to_problem().expect("valid");
    let uncertainty = s.uncertainty_si().expect("valid").expect("present");
    let mean = uncertainty.mean_for(&problem).expect("same parametrization");
    let runs = 37;
    let options = MonteCarloOptions { keep: runs, ..MonteCarloOptions::new(runs, 11) };
    let rows = OutputRows::All;
    let mc = exact_monte_carlo(&problem, &mean, &uncertainty, &NoiseModel::default(), &rows, &options).expect("runs");
    for (k, x) in draw_samples(&mean, &uncertainty, 11, 0, runs).iter().enumerate() {
        let h = x.apply(&problem).expect("valid").run_nonlinear().expect("runs");
        for (i, sample) in mc.samples[k].iter().enumerate() {
            let row = h.row(i);
            assert_eq!(sample[..], row[1..=12], "sample {k}, output {i}");
        }
    }
}
