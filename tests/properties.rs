//! Property tests (proptest) of the attitude algebra and of the error model (8): what must hold for
//! every flight and every error set, not just the ones the other tests picked.
//!
//! - `A` stays a rotation under random rates; angles -> DCM -> angles round-trips off the
//!   singularity.
//! - The linear model is exactly linear in `(dR0, dV0, dA0, b, M)`. `Problem` cannot take `dA0`
//!   directly (the article's angle errors and the rotation `phi0` both enter it nonlinearly), nor
//!   `M` (it is `(I + K)(I + N) - I`), so these properties drive the public RK4 step and right-hand
//!   side of (8) with any `dA0` and any `M`, after checking that the same loop reproduces
//!   `Problem::final_linear_state` bit for bit. Through `Problem` itself: linearity in
//!   `(dR0, dV0, b, k)` with `phi = 0` (then `M = K` to rounding) and in `(dR0, dV0, b, phi)` with
//!   `k = 0` (then `M = N` exactly).
//! - In the article's terms (angle errors, `k` with `phi`, `phi0`) a sign flip of every error source
//!   flips the linear and the exact errors to first order only: `x(p) + x(-p)` is second order.
//! - Splitting a segment on the step grid, and decimating the output, change nothing.
//!
//! Flights are short (tens of steps) so that the whole file runs in seconds in a debug build.
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};
use sins::model::rk4_step;
use sins::model::AffineError;
use sins::model::NavState;
use sins::model::{angles_from_dcm, dcm_from_angles, orthogonality_error, wrap_pi};
use sins::model::{joint_derivative, ErrorState, SensorErrors};
use sins::units::{DEG, DEG_PER_H};
use sins::{AttitudeError, BodyInputs, ErrorHistory, Flight, InitialAttitude, Problem, Segment, Segments, TriadErrors};

const STEP_S: f64 = 0.05;

fn config() -> Config {
    // A failing case is saved beside this file (tests/properties.proptest-regressions).
    Config {
        cases: 64,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..Config::default()
    }
}

// ---------------------------------------------------------------------------------------------
// Strategies.

fn vec3(max: f64) -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-max..max).prop_map(Vector3::from)
}

fn mat3(max: f64) -> impl Strategy<Value = Matrix3<f64>> {
    prop::array::uniform9(-max..max).prop_map(|a| Matrix3::from_row_slice(&a))
}

/// Yaw and roll anywhere, pitch within `max_pitch_deg` of level.
fn angles(max_pitch_deg: f64) -> impl Strategy<Value = Vector3<f64>> {
    use std::f64::consts::PI;
    (-PI..PI, -max_pitch_deg * DEG..max_pitch_deg * DEG, -PI..PI).prop_map(|(p, t, g)| Vector3::new(p, t, g))
}

/// One segment: a whole number of steps (1..=12), thrust-like accelerations, rates up to 0.5 rad/s.
#[derive(Debug, Clone, Copy)]
struct Piece {
    steps: u32,
    inputs: BodyInputs,
}

fn piece() -> impl Strategy<Value = Piece> {
    (1u32..=12, vec3(30.0), vec3(0.5))
        .prop_map(|(steps, a, w)| Piece { steps, inputs: BodyInputs { accel_m_s2: a, rate_rad_s: w } })
}

fn pieces() -> impl Strategy<Value = Vec<Piece>> {
    prop::collection::vec(piece(), 1..=3)
}

fn segments(pieces: &[Piece]) -> Flight {
    let s: Vec<Segment> =
        pieces.iter().map(|p| Segment { duration_s: f64::from(p.steps) * STEP_S, inputs: p.inputs }).collect();
    Flight::Segments(Segments::new(&s).expect("valid segments"))
}

fn total_steps(pieces: &[Piece]) -> u32 {
    pieces.iter().map(|p| p.steps).sum()
}

/// A problem over the whole flight: random start (position, velocity, attitude), the article's
/// launch-centred gravity, no errors.
#[derive(Debug, Clone)]
struct Nominal {
    pieces: Vec<Piece>,
    position_m: Vector3<f64>,
    velocity_m_s: Vector3<f64>,
    angles_rad: Vector3<f64>,
}

fn nominal() -> impl Strategy<Value = Nominal> {
    (pieces(), vec3(1e4), vec3(300.0), angles(80.0)).prop_map(|(pieces, position_m, velocity_m_s, angles_rad)| {
        Nominal { pieces, position_m, velocity_m_s, angles_rad }
    })
}

impl Nominal {
    fn problem(&self) -> Problem {
        let mut p = Problem::new(segments(&self.pieces), f64::from(total_steps(&self.pieces)) * STEP_S, STEP_S);
        p.position_m = self.position_m;
        p.velocity_m_s = self.velocity_m_s;
        p.attitude = InitialAttitude::Angles(self.angles_rad);
        p
    }
}

/// Every input of (8) that the error state depends on linearly, at the level of `M`.
#[derive(Debug, Clone, Copy)]
struct Sources {
    dr0: Vector3<f64>,
    dv0: Vector3<f64>,
    da0: Matrix3<f64>,
    accel: AffineError,
    gyro: AffineError,
}

fn sources() -> impl Strategy<Value = Sources> {
    (vec3(10.0), vec3(1.0), mat3(1e-2), vec3(0.05), mat3(1e-2), vec3(1e-4), mat3(1e-2)).prop_map(
        |(dr0, dv0, da0, ba, ma, bg, mg)| Sources {
            dr0,
            dv0,
            da0,
            accel: AffineError { bias: ba, matrix: ma },
            gyro: AffineError { bias: bg, matrix: mg },
        },
    )
}

impl Sources {
    fn combine(&self, other: &Self, c: f64) -> Self {
        let af = |a: &AffineError, b: &AffineError| AffineError {
            bias: a.bias + c * b.bias,
            matrix: a.matrix + c * b.matrix,
        };
        Self {
            dr0: self.dr0 + c * other.dr0,
            dv0: self.dv0 + c * other.dv0,
            da0: self.da0 + c * other.da0,
            accel: af(&self.accel, &other.accel),
            gyro: af(&self.gyro, &other.gyro),
        }
    }
    fn negated(&self) -> Self {
        let neg = |a: &AffineError| AffineError { bias: -a.bias, matrix: -a.matrix };
        Self { dr0: -self.dr0, dv0: -self.dv0, da0: -self.da0, accel: neg(&self.accel), gyro: neg(&self.gyro) }
    }
}

// ---------------------------------------------------------------------------------------------
// The loop of `Problem::final_linear_state`, open to any `dA0` and any `M`.

/// The integration loop of the library (`problem::integrate`) written out with its public parts:
/// the grid, the flight's RK4 inputs, the sensor errors, `rk4_step` and the right-hand side of (8).
fn integrate_8(p: &Problem, e0: ErrorState, sensors: &SensorErrors) -> (NavState, ErrorState) {
    let grid = p.validate().expect("a valid problem");
    let gravity = p.gravity;
    let mut x = (p.initial_state(), e0);
    let mut cursor = 0;
    for k in 0..grid.steps {
        #[allow(clippy::cast_precision_loss)]
        let t_s = grid.start_s + k as f64 * grid.step_s;
        let h = if k + 1 == grid.steps { grid.last_step_s } else { grid.step_s };
        let driven = p.flight.step_inputs(&mut cursor, t_s, h).map(|i| sensors.drive(&i));
        x = rk4_step(&x, h, &driven, |x, d| joint_derivative(x, d, &gravity));
    }
    x
}

fn run_sources(p: &Problem, s: &Sources) -> ErrorState {
    let e0 = ErrorState { dv_m_s: s.dv0, dr_m: s.dr0, da: s.da0 };
    integrate_8(p, e0, &SensorErrors { accelerometer: s.accel, gyro: s.gyro }).1
}

/// Components of an error state as one list, for comparisons.
fn flat(e: &ErrorState) -> Vec<f64> {
    e.dv_m_s.iter().chain(e.dr_m.iter()).chain(e.da.iter()).copied().collect()
}

/// `max |a - b|` against `max(|a|, |b|)`, per kind of quantity, so that the small `dA` entries are
/// not judged against metres.
fn close_states(a: &ErrorState, b: &ErrorState, relative: f64) -> Result<(), TestCaseError> {
    for (name, x, y) in [
        ("dV", a.dv_m_s.as_slice(), b.dv_m_s.as_slice()),
        ("dR", a.dr_m.as_slice(), b.dr_m.as_slice()),
        ("dA", a.da.as_slice(), b.da.as_slice()),
    ] {
        let scale = x.iter().chain(y).fold(0.0_f64, |m, v| m.max(v.abs()));
        let diff = x.iter().zip(y).fold(0.0_f64, |m, (u, v)| m.max((u - v).abs()));
        prop_assert!(
            diff <= relative * scale + 1e-300,
            "{name}: {x:?} vs {y:?} (difference {diff:e}, scale {scale:e})"
        );
    }
    Ok(())
}

fn max_abs(v: &[Vector3<f64>]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.amax()))
}

/// Every series of two histories agree to `relative` of their size, row by row.
fn close_histories(a: &ErrorHistory, b: &ErrorHistory, relative: f64) -> Result<(), TestCaseError> {
    prop_assert_eq!(a.len(), b.len());
    prop_assert_eq!(&a.t_s, &b.t_s);
    for (name, x, y) in [("dR", &a.dr_m, &b.dr_m), ("dV", &a.dv_m_s, &b.dv_m_s), ("phi", &a.phi_rad, &b.phi_rad)] {
        let scale = max_abs(x).max(max_abs(y));
        for (i, (u, v)) in x.iter().zip(y.iter()).enumerate() {
            prop_assert!((u - v).amax() <= relative * scale + 1e-300, "{name}[{i}]: {u:?} vs {v:?} (scale {scale:e})");
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Attitude.

proptest! {
    #![proptest_config(config())]

    #[test]
    fn a_stays_a_rotation_under_random_rates(n in nominal()) {
        let (nominal, _) = n.problem().final_linear_state().unwrap();
        let drift = orthogonality_error(&nominal.a);
        // RK4 leaves the rotations by about (|omega| h)^5 / 120 a step: up to 1e-9 a step at the
        // strategy's largest rate (0.87 rad/s, h = 0.05 s), 36 steps at most.
        prop_assert!(drift < 4e-8, "|A^T A - I| = {:e}", drift);
        prop_assert!((nominal.a.determinant() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn angles_dcm_angles_round_trips_off_the_singularity(a in angles(89.0)) {
        let m = dcm_from_angles(&a);
        prop_assert!(orthogonality_error(&m) < 1e-14);
        prop_assert!((m.determinant() - 1.0).abs() < 1e-14);
        let back = angles_from_dcm(&m);
        for i in 0..3 {
            // Yaw and roll lose digits like 1/cos(theta) (<= 57 at 89 deg).
            prop_assert!(wrap_pi(back[i] - a[i]).abs() < 1e-12, "{:?} -> {:?}", a, back);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Exact linearity of (8) in (dR0, dV0, dA0, b, M).

proptest! {
    #![proptest_config(config())]

    #[test]
    fn the_written_out_loop_is_the_librarys(n in nominal(), dr0 in vec3(10.0), scale in vec3(1e-2), phi in prop::array::uniform6(-10.0..10.0f64), d in vec3(1.0)) {
        let mut p = n.problem();
        p.initial_errors.position_m = dr0;
        p.initial_errors.attitude = AttitudeError::Angles(d * DEG);
        p.accelerometer = TriadErrors::accelerometer([0.01, -0.02, 0.03], scale.into(), phi);
        p.gyro = TriadErrors::gyro([1.0, 2.0, -3.0], (-scale).into(), phi.map(|v| -v));
        let (nominal, error) = p.final_linear_state().unwrap();
        let (mine_nominal, mine) = integrate_8(&p, p.initial_error_state(), &p.sensor_errors());
        prop_assert_eq!(mine_nominal, nominal);
        prop_assert_eq!(mine, error);
    }

    #[test]
    fn superposition_in_every_linear_source(n in nominal(), s1 in sources(), s2 in sources(), c in -3.0..3.0f64) {
        let p = n.problem();
        let sum = run_sources(&p, &s1.combine(&s2, c));
        let (x1, x2) = (run_sources(&p, &s1), run_sources(&p, &s2));
        let expected = ErrorState { dv_m_s: x1.dv_m_s + c * x2.dv_m_s, dr_m: x1.dr_m + c * x2.dr_m, da: x1.da + c * x2.da };
        close_states(&sum, &expected, 1e-11)?;
    }

    #[test]
    fn flipping_every_linear_source_flips_the_error_exactly(n in nominal(), s in sources()) {
        let p = n.problem();
        let (plus, minus) = (run_sources(&p, &s), run_sources(&p, &s.negated()));
        // IEEE arithmetic is symmetric under negation and the nominal does not see the errors:
        // bit for bit.
        prop_assert_eq!(flat(&minus), flat(&plus).iter().map(|v| -v).collect::<Vec<_>>());
    }
}

/// `(dR0, dV0)` and one triad's worth of sensor errors per triad, in the units of `TriadErrors`.
#[derive(Debug, Clone, Copy)]
struct ProblemSources {
    dr0: Vector3<f64>,
    dv0: Vector3<f64>,
    accel: TriadErrors,
    gyro: TriadErrors,
}

/// With `with_scale`, biases and scale errors with `phi = 0` (`M = K` to rounding); otherwise
/// biases and non-orthogonality with `k = 0` (`M = N` exactly).
fn problem_sources(with_scale: bool) -> impl Strategy<Value = ProblemSources> {
    let triad = move |bias: f64| {
        (vec3(bias), vec3(1e-2), prop::array::uniform6(-3e-3..3e-3f64)).prop_map(move |(b, k, phi)| {
            if with_scale {
                TriadErrors { bias: b, scale: k, nonorthogonality_rad: [0.0; 6] }
            } else {
                TriadErrors { bias: b, scale: Vector3::zeros(), nonorthogonality_rad: phi }
            }
        })
    };
    (vec3(10.0), vec3(1.0), triad(0.05), triad(100.0 * DEG_PER_H)).prop_map(|(dr0, dv0, accel, gyro)| ProblemSources {
        dr0,
        dv0,
        accel,
        gyro,
    })
}

impl ProblemSources {
    fn apply(&self, p: &Problem) -> Problem {
        let mut q = p.clone();
        q.initial_errors.position_m = self.dr0;
        q.initial_errors.velocity_m_s = self.dv0;
        q.accelerometer = self.accel;
        q.gyro = self.gyro;
        q
    }
    fn combine(&self, o: &Self, c: f64) -> Self {
        let t = |a: &TriadErrors, b: &TriadErrors| {
            let mut phi = a.nonorthogonality_rad;
            for (x, y) in phi.iter_mut().zip(b.nonorthogonality_rad) {
                *x += c * y;
            }
            TriadErrors { bias: a.bias + c * b.bias, scale: a.scale + c * b.scale, nonorthogonality_rad: phi }
        };
        Self {
            dr0: self.dr0 + c * o.dr0,
            dv0: self.dv0 + c * o.dv0,
            accel: t(&self.accel, &o.accel),
            gyro: t(&self.gyro, &o.gyro),
        }
    }
    fn negated(&self) -> Self {
        let t = |a: &TriadErrors| TriadErrors {
            bias: -a.bias,
            scale: -a.scale,
            nonorthogonality_rad: a.nonorthogonality_rad.map(|v| -v),
        };
        Self { dr0: -self.dr0, dv0: -self.dv0, accel: t(&self.accel), gyro: t(&self.gyro) }
    }
}

/// `a + c b`, series by series.
fn combined(a: &ErrorHistory, b: &ErrorHistory, c: f64) -> ErrorHistory {
    let mix = |x: &[Vector3<f64>], y: &[Vector3<f64>]| x.iter().zip(y).map(|(u, v)| u + c * v).collect();
    ErrorHistory {
        t_s: a.t_s.clone(),
        dr_m: mix(&a.dr_m, &b.dr_m),
        dv_m_s: mix(&a.dv_m_s, &b.dv_m_s),
        phi_rad: mix(&a.phi_rad, &b.phi_rad),
        ..ErrorHistory::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn problem_runs_superpose_in_dr0_dv0_b_and_k_or_phi(
        n in nominal(),
        (s1, s2) in any::<bool>().prop_flat_map(|with_scale| (problem_sources(with_scale), problem_sources(with_scale))),
        c in -3.0..3.0f64,
    ) {
        let p = n.problem();
        let run = |s: &ProblemSources| s.apply(&p).run_linear().unwrap();
        let sum = run(&s1.combine(&s2, c));
        close_histories(&sum, &combined(&run(&s1), &run(&s2), c), 1e-11)?;
    }

    #[test]
    fn problem_runs_flip_with_every_source(n in nominal(), s in problem_sources(false), k in problem_sources(true)) {
        let p = n.problem();
        // b and phi with k = 0: M = N exactly, so the flip is exact, on every row.
        let (plus, minus) = (s.apply(&p).run_linear().unwrap(), s.negated().apply(&p).run_linear().unwrap());
        prop_assert_eq!(&plus.t_s, &minus.t_s);
        for (x, y) in [(&plus.dr_m, &minus.dr_m), (&plus.dv_m_s, &minus.dv_m_s), (&plus.phi_rad, &minus.phi_rad)] {
            for (u, v) in x.iter().zip(y.iter()) {
                prop_assert_eq!(*u, -*v);
            }
        }
        // b and k with phi = 0: M = (1 + k) - 1 per axis, which rounds differently for +k and -k.
        let (plus, minus) = (k.apply(&p).run_linear().unwrap(), k.negated().apply(&p).run_linear().unwrap());
        close_histories(&plus, &negate(&minus), 1e-12)?;
    }
}

fn negate(h: &ErrorHistory) -> ErrorHistory {
    let n = |x: &[Vector3<f64>]| x.iter().map(|v| -v).collect();
    ErrorHistory {
        t_s: h.t_s.clone(),
        dr_m: n(&h.dr_m),
        dv_m_s: n(&h.dv_m_s),
        phi_rad: n(&h.phi_rad),
        ..ErrorHistory::default()
    }
}

// ---------------------------------------------------------------------------------------------
// The article's terms: first order only.

/// Every error source of the article, sized so that the second-order terms are well above
/// rounding: angle errors up to 1 deg (or a rotation phi0), k up to 1 %, phi up to 10 arcmin.
#[derive(Debug, Clone, Copy)]
struct ArticleErrors {
    rotation: bool,
    dangles_deg: Vector3<f64>,
    dr0: Vector3<f64>,
    dv0: Vector3<f64>,
    accel: ([f64; 3], [f64; 3], [f64; 6]),
    gyro: ([f64; 3], [f64; 3], [f64; 6]),
}

fn signed(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo..hi, any::<bool>()).prop_map(|(v, negative)| if negative { -v } else { v })
}

fn article_errors() -> impl Strategy<Value = ArticleErrors> {
    let three = move |lo: f64, hi: f64| [signed(lo, hi), signed(lo, hi), signed(lo, hi)];
    let six = |lo: f64, hi: f64| {
        [signed(lo, hi), signed(lo, hi), signed(lo, hi), signed(lo, hi), signed(lo, hi), signed(lo, hi)]
    };
    (
        any::<bool>(),
        three(0.2, 1.0),
        vec3(10.0),
        vec3(1.0),
        (three(1e-3, 0.05), three(1e-3, 1e-2), six(1.0, 10.0)),
        (three(1.0, 100.0), three(1e-3, 1e-2), six(1.0, 10.0)),
    )
        .prop_map(|(rotation, d, dr0, dv0, accel, gyro)| ArticleErrors {
            rotation,
            dangles_deg: Vector3::from(d),
            dr0,
            dv0,
            accel,
            gyro,
        })
}

impl ArticleErrors {
    /// The problem with every source multiplied by `factor`.
    fn apply(&self, p: &Problem, factor: f64) -> Problem {
        let mut q = p.clone();
        let s3 = |v: [f64; 3]| v.map(|x| x * factor);
        let s6 = |v: [f64; 6]| v.map(|x| x * factor);
        q.initial_errors.position_m = self.dr0 * factor;
        q.initial_errors.velocity_m_s = self.dv0 * factor;
        q.initial_errors.attitude = if self.rotation {
            AttitudeError::Rotation(self.dangles_deg * (DEG * factor))
        } else {
            AttitudeError::Angles(self.dangles_deg * (DEG * factor))
        };
        q.accelerometer = TriadErrors::accelerometer(s3(self.accel.0), s3(self.accel.1), s6(self.accel.2));
        q.gyro = TriadErrors::gyro(s3(self.gyro.0), s3(self.gyro.1), s6(self.gyro.2));
        q
    }
}

/// `|x(f p) + x(-f p)|` and `|x(f p)|` at the last time, for dR, dV and phi.
fn flip_sums(run: &dyn Fn(&Problem) -> ErrorHistory, p: &Problem, e: &ArticleErrors, f: f64) -> [(f64, f64); 3] {
    let (plus, minus) = (run(&e.apply(p, f)), run(&e.apply(p, -f)));
    let last = plus.len() - 1;
    let pair = |x: &[Vector3<f64>], y: &[Vector3<f64>]| ((x[last] + y[last]).norm(), x[last].norm());
    [pair(&plus.dr_m, &minus.dr_m), pair(&plus.dv_m_s, &minus.dv_m_s), pair(&plus.phi_rad, &minus.phi_rad)]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn article_sources_flip_the_errors_to_first_order_only(n in nominal(), e in article_errors()) {
        let p = n.problem();
        let linear = |q: &Problem| q.run_linear().unwrap();
        let exact = |q: &Problem| q.run_nonlinear().unwrap();
        for (model, run) in [("linear", &linear as &dyn Fn(&Problem) -> ErrorHistory), ("nonlinear", &exact)] {
            let (full, tenth) = (flip_sums(run, &p, &e, 1.0), flip_sums(run, &p, &e, 0.1));
            for (name, (s1, x1), (s01, _)) in [("dR", full[0], tenth[0]), ("dV", full[1], tenth[1]), ("phi", full[2], tenth[2])] {
                // Not an exact flip: the sum is a visible fraction of the error. Some draws make
                // the second-order part too small to measure against the runs' rounding (it was
                // 9.5e-8 of |x| in one): those are set aside, not failed; a model that flipped
                // exactly would set every draw aside, which proptest reports as a failure.
                prop_assume!(s1 > 1e-7 * x1, "a second-order part below measurement");
                // ... and it is second order: a tenth of every source gives a hundredth of it.
                let ratio = s1 / s01;
                prop_assert!((95.0..=105.0).contains(&ratio), "{} {}: sums {:e} -> {:e}, ratio {}", model, name, s1, s01, ratio);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Invariance: splitting a segment, decimating the output.

/// Histories that agree to `relative` of each series' size in every series.
fn same_everywhere(a: &ErrorHistory, b: &ErrorHistory, relative: f64) -> Result<(), TestCaseError> {
    prop_assert_eq!(&a.t_s, &b.t_s);
    for (name, x, y) in [
        ("dR", &a.dr_m, &b.dr_m),
        ("dV", &a.dv_m_s, &b.dv_m_s),
        ("dangles", &a.dangles_rad, &b.dangles_rad),
        ("phi", &a.phi_rad, &b.phi_rad),
        ("R", &a.r_m, &b.r_m),
        ("V", &a.v_m_s, &b.v_m_s),
        ("angles", &a.angles_rad, &b.angles_rad),
    ] {
        let scale = max_abs(x).max(max_abs(y));
        for (i, (u, v)) in x.iter().zip(y.iter()).enumerate() {
            prop_assert!((u - v).amax() <= relative * scale, "{name}[{i}]: {u:?} vs {v:?}");
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn splitting_a_segment_on_the_step_grid_changes_nothing(n in nominal(), e in article_errors(), which in any::<prop::sample::Index>(), at in any::<prop::sample::Index>()) {
        let mut n = n;
        // Make sure some segment is long enough to split.
        n.pieces[0].steps = n.pieces[0].steps.max(2);
        let splittable: Vec<usize> = (0..n.pieces.len()).filter(|&i| n.pieces[i].steps >= 2).collect();
        let i = splittable[which.index(splittable.len())];
        let first = 1 + u32::try_from(at.index(n.pieces[i].steps as usize - 1)).unwrap();
        let mut split = n.pieces.clone();
        let whole = split[i];
        split[i].steps = first;
        split.insert(i + 1, Piece { steps: whole.steps - first, inputs: whole.inputs });
        let p = e.apply(&n.problem(), 1.0);
        let mut q = p.clone();
        q.flight = segments(&split);
        same_everywhere(&p.run_linear().unwrap(), &q.run_linear().unwrap(), 1e-12)?;
        same_everywhere(&p.run_nonlinear().unwrap(), &q.run_nonlinear().unwrap(), 1e-12)?;
    }

    #[test]
    fn output_decimation_gives_bit_identical_values_at_shared_times(n in nominal(), e in article_errors(), every in 2usize..=7, fraction in 0.3..1.0f64) {
        let mut p = e.apply(&n.problem(), 1.0);
        // Often not a whole number of steps: the last, shorter step is always kept.
        p.duration_s *= fraction;
        p.duration_s = p.duration_s.max(STEP_S);
        let mut q = p.clone();
        q.output_every = every;
        for (full, decimated) in [(p.run_linear().unwrap(), q.run_linear().unwrap()), (p.run_nonlinear().unwrap(), q.run_nonlinear().unwrap())] {
            prop_assert_eq!(decimated.t_s[0], full.t_s[0]);
            prop_assert_eq!(decimated.t_s.last(), full.t_s.last());
            let mut j = 0;
            for (i, t) in decimated.t_s.iter().enumerate() {
                while full.t_s[j] != *t {
                    j += 1;
                }
                prop_assert_eq!(decimated.row(i), full.row(j), "t = {}", t);
                prop_assert_eq!((decimated.accel_m_s2[i], decimated.rate_rad_s[i]), (full.accel_m_s2[j], full.rate_rad_s[j]));
            }
        }
    }
}
