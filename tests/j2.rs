//! The J2 gravity model (docs/METHOD.md section 9): its gradient is the derivative of `g`, the
//! gravity error is that gradient applied to `dR`, a free-falling orbit's node precesses at the
//! closed-form rate, bad settings are refused naming the field, the batch engine's rows under J2
//! equal their single runs, and a point-mass scenario's results do not depend on whether the model
//! is named.
use nalgebra::{Matrix3, Vector3};
use sins::batch::{BatchOut, ExactBatch, LinearBatch, SimdPath, SuperposedBatch};
use sins::model::{EQUATORIAL_RADIUS_M, J2_EARTH, MU_EARTH_M3_S2};
use sins::run::SENSOR_PARAMETERS;
use sins::{BodyInputs, ErrorHistory, Flight, Gravity, Problem, Scenario, SinsError};
use std::f64::consts::PI;

/// Geocentric J2 gravity about a tilted polar axis (so that no component is zero by symmetry).
fn tilted_j2() -> Gravity {
    Gravity::geocentric().with_j2(Vector3::new(0.3, -0.2, 1.0).normalize())
}

/// Positions at low, middle and high latitude, near and far.
fn positions() -> [Vector3<f64>; 4] {
    [
        Vector3::new(6_878_137.0, 0.0, 0.0),
        Vector3::new(3_000_000.0, -4_000_000.0, 5_000_000.0),
        Vector3::new(-1_000_000.0, 500_000.0, 6_700_000.0),
        Vector3::new(20_000_000.0, 15_000_000.0, -9_000_000.0),
    ]
}

#[test]
fn the_gradient_is_the_derivative_of_g() {
    let gravity = tilted_j2();
    for r in positions() {
        let (g, gradient) = gravity.acceleration_and_gradient(&r);
        assert_eq!(g, gravity.acceleration(&r));
        // Step 1e-5 |R|: truncation ~(h/r)^2 = 1e-10 relative, cancellation ~1e-16 |g| / (h |G|) ~ 1e-11.
        let h = 1e-5 * r.norm();
        let mut differences = Matrix3::zeros();
        for j in 0..3 {
            let mut e = Vector3::zeros();
            e[j] = h;
            differences.set_column(j, &((gravity.acceleration(&(r + e)) - gravity.acceleration(&(r - e))) / (2.0 * h)));
        }
        let relative = (gradient - differences).amax() / gradient.amax();
        assert!(relative < 1e-8, "at {r:?}: {relative:e}");
        // The J2 part alone, so that the check is not swamped by the point mass.
        let point_mass = Gravity::geocentric();
        let j2_part = gradient - point_mass.acceleration_and_gradient(&r).1;
        let mut j2_differences = Matrix3::zeros();
        for j in 0..3 {
            let mut e = Vector3::zeros();
            e[j] = h;
            let plus = gravity.acceleration(&(r + e)) - point_mass.acceleration(&(r + e));
            let minus = gravity.acceleration(&(r - e)) - point_mass.acceleration(&(r - e));
            j2_differences.set_column(j, &((plus - minus) / (2.0 * h)));
        }
        let j2_relative = (j2_part - j2_differences).amax() / j2_part.amax();
        assert!(j2_relative < 1e-8, "J2 part at {r:?}: {j2_relative:e}");
        // Symmetric and traceless: the Hessian of a potential in empty space (to the rounding of
        // the difference of two gradients, 1e-16 |G| / |G_J2|).
        assert!((j2_part - j2_part.transpose()).amax() < 1e-12 * j2_part.amax());
        assert!(j2_part.trace().abs() < 1e-12 * j2_part.amax());
    }
}

#[test]
fn the_gravity_error_is_the_gradient_times_the_position_error() {
    let gravity = tilted_j2();
    let dr = Vector3::new(30.0, -12.0, 7.0);
    for r in positions() {
        let (g, gradient) = gravity.acceleration_and_gradient(&r);
        let (g2, dg) = gravity.acceleration_and_error(&r, &dr);
        assert_eq!(g, g2);
        let expected = gradient * dr;
        assert!((dg - expected).norm() < 1e-14 * expected.norm(), "at {r:?}");
    }
}

#[test]
fn the_j2_term_has_its_size_and_direction() {
    // At the equator on the axis-free side: g_J2 = -k/r^4 u, radial, 1.5 J2 (a/r)^2 of the point mass.
    let gravity = Gravity::geocentric().with_j2(Vector3::z());
    let r = Vector3::new(EQUATORIAL_RADIUS_M, 0.0, 0.0);
    let j2 = gravity.acceleration(&r) - Gravity::geocentric().acceleration(&r);
    let expected = -1.5 * J2_EARTH * MU_EARTH_M3_S2 / EQUATORIAL_RADIUS_M.powi(2);
    assert!((j2.x - expected).abs() < 1e-12 * expected.abs()); // the difference of two g: 1e-16 |g| / |g_J2|
    assert_eq!((j2.y, j2.z), (0.0, 0.0));
    // Over the pole u = e, zeta = 1: (1 - 5) u + 2 e = -2 e, so g_J2 = 2 k/r^4 e, outward (less pull).
    let pole = Vector3::new(0.0, 0.0, EQUATORIAL_RADIUS_M);
    let j2_pole = gravity.acceleration(&pole) - Gravity::geocentric().acceleration(&pole);
    assert!((j2_pole.z + 2.0 * expected).abs() < 1e-12 * expected.abs());
    assert_eq!((j2_pole.x, j2_pole.y), (0.0, 0.0));
}

/// The free-falling body: no specific force, no rotation (the body stays inertial).
fn free_fall() -> Flight {
    Flight::from_fn(|_| BodyInputs { accel_m_s2: Vector3::zeros(), rate_rad_s: Vector3::zeros() })
}

/// The right ascension of the ascending node about `e`, from the angular momentum `R x V`
/// (reference direction x, e = z).
fn node_rad(r: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
    let h = r.cross(v);
    let node = Vector3::z().cross(&h);
    node.y.atan2(node.x)
}

#[test]
fn the_node_precesses_at_the_closed_form_rate() {
    // A 500 km circular orbit at 50 deg inclination, started at its ascending node.
    let (radius_m, inclination) = (EQUATORIAL_RADIUS_M + 500e3, 50.0 * PI / 180.0);
    let mu = MU_EARTH_M3_S2;
    let speed = (mu / radius_m).sqrt();
    let n = (mu / radius_m.powi(3)).sqrt();
    let period_s = 2.0 * PI / n;
    let orbits = 5.0;
    let mut p = Problem::new(free_fall(), (orbits * period_s + 60.0).floor(), 2.0);
    p.gravity = Gravity::geocentric().with_j2(Vector3::z());
    p.position_m = Vector3::new(radius_m, 0.0, 0.0);
    p.velocity_m_s = speed * Vector3::new(0.0, inclination.cos(), inclination.sin());
    p.initial_errors.position_m = Vector3::new(1.0, 0.0, 0.0);
    let history = p.run_linear().expect("the orbit runs");
    // The node at each ascending crossing of the equator: there the short-period terms of the node
    // repeat, so crossing-to-crossing differences are the secular drift alone. Between samples the
    // crossing and the node are interpolated linearly (the node moves 2e-6 rad per step).
    let mut crossings = vec![(0.0, node_rad(&history.r_m[0], &history.v_m_s[0]))];
    for k in 1..history.t_s.len() {
        let (z0, z1) = (history.r_m[k - 1].z, history.r_m[k].z);
        if z0 < 0.0 && z1 >= 0.0 {
            let f = z0 / (z0 - z1);
            let t = history.t_s[k - 1] + f * (history.t_s[k] - history.t_s[k - 1]);
            let (w0, w1) =
                (node_rad(&history.r_m[k - 1], &history.v_m_s[k - 1]), node_rad(&history.r_m[k], &history.v_m_s[k]));
            crossings.push((t, w0 + f * (w1 - w0)));
        }
    }
    assert_eq!(crossings.len(), 6, "five full orbits");
    let (t_last, node_last) = *crossings.last().unwrap();
    let measured = (node_last - crossings[0].1) / t_last;
    let semi_latus_rectum_m = radius_m; // circular: p = a (1 - e^2) = r
    let closed_form = -1.5 * n * J2_EARTH * (EQUATORIAL_RADIUS_M / semi_latus_rectum_m).powi(2) * inclination.cos();
    let relative = (measured / closed_form - 1.0).abs();
    println!("node drift {measured:e} rad/s, closed form {closed_form:e} rad/s, relative {relative:e}");
    assert!(relative < 0.01, "measured {measured:e}, closed form {closed_form:e}");
    // The point mass alone keeps the node fixed (to the integration's accuracy).
    p.gravity = Gravity::geocentric();
    let point_mass = p.run_linear().unwrap();
    let last = point_mass.t_s.len() - 1;
    let fixed = node_rad(&point_mass.r_m[last], &point_mass.v_m_s[last]);
    assert!(fixed.abs() < 1e-9, "point-mass node moved {fixed:e} rad");
}

#[test]
fn the_linear_model_carries_the_j2_gradient() {
    // One orbit with a 10 m initial position error: the linear errors (8) with G_J2 equal the
    // exact errors to second order in the error, and differ from the point-mass linear errors
    // by the J2 gradient's effect (much more than that agreement).
    let radius_m = EQUATORIAL_RADIUS_M + 500e3;
    let speed = (MU_EARTH_M3_S2 / radius_m).sqrt();
    let mut p = Problem::new(free_fall(), 5600.0, 2.0);
    p.output_every = 100;
    p.gravity = Gravity::geocentric().with_j2(Vector3::new(0.0, 0.6, 0.8));
    p.position_m = Vector3::new(radius_m, 0.0, 0.0);
    p.velocity_m_s = speed * Vector3::new(0.0, 0.8, 0.6);
    p.initial_errors.position_m = Vector3::new(10.0, -5.0, 3.0);
    let (linear, exact) = (p.run_linear().unwrap(), p.run_nonlinear().unwrap());
    let mut pm = p.clone();
    pm.gravity.model = sins::GravityModel::PointMass;
    let point_mass = pm.run_linear().unwrap();
    let last = linear.t_s.len() - 1;
    let (l, e, m) = (linear.dr_m[last], exact.dr_m[last], point_mass.dr_m[last]);
    let agreement = (l - e).norm() / e.norm();
    let j2_effect = (l - m).norm() / e.norm();
    println!("linear vs exact {agreement:e}, J2 vs point-mass linear {j2_effect:e}");
    assert!(agreement < 1e-4, "{agreement:e}");
    assert!(j2_effect > 100.0 * agreement, "{j2_effect:e}");
}

fn field_of(e: &SinsError) -> &str {
    match e {
        SinsError::NonFinite { field, .. } | SinsError::OutOfRange { field, .. } | SinsError::Invalid { field, .. } => {
            field
        }
        other => panic!("no field in {other:?}"),
    }
}

const BASE: &str = "duration_s = 1.0\nstep_s = 0.1\n[flight]\n[[flight.segment]]\nduration_s = 1.0\n";

fn scenario_error(gravity: &str) -> SinsError {
    Scenario::from_toml_str(&format!("{BASE}[gravity]\n{gravity}")).and_then(|s| s.to_problem()).expect_err(gravity)
}

#[test]
fn bad_j2_settings_are_refused_naming_the_field() {
    for (gravity, field) in [
        ("model = \"j2\"\n", "gravity.polar_axis"),
        ("model = \"j2\"\npolar_axis = [0.0, 1.0, 0.1]\n", "gravity.polar_axis"),
        ("model = \"j2\"\npolar_axis = [0.0, 0.0, 0.0]\n", "gravity.polar_axis"),
        ("polar_axis = [0.0, 1.0, 0.0]\n", "gravity.polar_axis"),
        ("model = \"point_mass\"\npolar_axis = [0.0, 1.0, 0.0]\n", "gravity.polar_axis"),
    ] {
        let e = scenario_error(gravity);
        assert_eq!(field_of(&e), field, "{gravity}: {e}");
        assert!(e.to_string().contains(field), "{e}");
    }
    // An unknown model is a parse error that names the key and the choices.
    let e = scenario_error("model = \"j3\"\n").to_string();
    assert!(e.contains("model") && e.contains("point_mass") && e.contains("j2"), "{e}");
    // In code: a non-unit or non-finite axis.
    let mut p = Problem::new(free_fall(), 1.0, 0.1);
    for axis in [Vector3::new(0.0, 1.0 + 1e-8, 0.0), Vector3::new(f64::NAN, 0.0, 1.0)] {
        p.gravity = Gravity::default().with_j2(axis);
        let e = p.validate().expect_err("bad axis");
        assert!(field_of(&e).starts_with("gravity.polar_axis"), "{e}");
    }
    // Within the tolerance is accepted.
    p.gravity = Gravity::default().with_j2(Vector3::new(0.0, 1.0 + 1e-10, 0.0));
    assert!(p.validate().is_ok());
}

#[test]
fn a_j2_scenario_reads_back_as_written() {
    let text = format!("{BASE}[gravity]\nmodel = \"j2\"\npolar_axis = [0.0, 0.6, 0.8]\n");
    let s = Scenario::from_toml_str(&text).unwrap();
    let again = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
    assert_eq!(s, again);
    let json = Scenario::from_json_str(&s.to_json_string().unwrap()).unwrap();
    assert_eq!(s, json);
    assert_eq!(s.to_problem().unwrap().gravity, Gravity::default().with_j2(Vector3::new(0.0, 0.6, 0.8)));
    // A point-mass scenario does not gain a model key when written.
    let plain = Scenario::from_toml_str(BASE).unwrap().to_toml_string().unwrap();
    assert!(!plain.contains("model") && !plain.contains("polar_axis"), "{plain}");
}

#[test]
fn point_mass_named_or_default_gives_the_same_bits() {
    let article = sins::article::article_example();
    let mut named = article.clone();
    named.gravity.model = Some(sins::io::GravityModelName::PointMass);
    let text = article.to_toml_string().unwrap().replace("[gravity]\n", "[gravity]\nmodel = \"point_mass\"\n");
    assert!(text.contains("model = \"point_mass\""));
    let from_text = Scenario::from_toml_str(&text).unwrap();
    let reference = article.to_problem().unwrap();
    for s in [named, from_text] {
        let p = s.to_problem().unwrap();
        assert_eq!(p.gravity, reference.gravity);
        assert_eq!(p.run_linear().unwrap(), reference.run_linear().unwrap());
        assert_eq!(p.run_nonlinear().unwrap(), reference.run_nonlinear().unwrap());
    }
}

/// A batch's four outputs (`dR`, `dV`, angle errors, `phi`), row-major, `3 times` numbers per row.
struct BatchRows {
    values: [Vec<f64>; 4],
    times: usize,
}

impl BatchRows {
    fn new(rows: usize, times: usize) -> Self {
        Self { values: std::array::from_fn(|_| vec![0.0; rows * times * 3]), times }
    }

    fn out(&mut self) -> BatchOut<'_> {
        let [dr, dv, dangles, phi] = &mut self.values;
        BatchOut { dr, dv, dangles, phi }
    }

    /// Output `k`'s series of row `row`.
    fn series(&self, k: usize, row: usize) -> Vec<Vector3<f64>> {
        let n = self.times * 3;
        self.values[k][row * n..(row + 1) * n].chunks_exact(3).map(Vector3::from_column_slice).collect()
    }
}

/// A single run's four outputs at its last `times` output times.
fn run_series(h: &ErrorHistory, k: usize, times: usize) -> Vec<Vector3<f64>> {
    let series = [&h.dr_m, &h.dv_m_s, &h.dangles_rad, &h.phi_rad][k];
    series[series.len() - times..].to_vec()
}

fn same_bits(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> bool {
    a.len() == b.len() && a.iter().flatten().zip(b.iter().flatten()).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn the_batch_engine_takes_j2() {
    // Each row of a J2 batch against the single runs with that row's sensor errors: the linear and
    // exact batches to the bit (the lanes do the scalar code's operations in its order), the
    // superposed final values to rounding (S's columns are integrated apart; the bound of
    // tests/batch.rs, which compares every SIMD path on a J2 launch) and a row without sensor
    // errors to the bit.
    let mut p = sins::article::article_example().to_problem().unwrap();
    p.gravity = p.gravity.with_j2(Vector3::z());
    p.initial_errors.position_m = Vector3::new(10.0, -5.0, 3.0);
    let article = p.sensor_parameters();
    let rows: Vec<[f64; SENSOR_PARAMETERS]> = [0.0, 1.0, -0.7, 2.0, 0.4]
        .iter()
        .map(|f| std::array::from_fn(|j| article[j] * (f - 0.1 * (j % 5) as f64 * f)))
        .collect();
    let params: Vec<f64> = rows.iter().flatten().copied().collect();
    let singles: Vec<(ErrorHistory, ErrorHistory)> = rows
        .iter()
        .map(|r| {
            let q = p.with_sensor_parameters(r).unwrap();
            (q.run_linear().unwrap(), q.run_nonlinear().unwrap())
        })
        .collect();
    let path = SimdPath::detected();
    for final_only in [false, true] {
        let linear = LinearBatch::new(&p, final_only).unwrap();
        let exact = ExactBatch::new(&p, final_only).unwrap();
        let (mut l, mut e) = (BatchRows::new(rows.len(), linear.times()), BatchRows::new(rows.len(), exact.times()));
        let (mut l_done, mut e_done) = (vec![false; rows.len()], vec![false; rows.len()]);
        linear.run(path, &params, l.out(), &mut l_done, None).unwrap();
        exact.run(path, &params, e.out(), &mut e_done, None).unwrap();
        assert!(l_done.iter().chain(&e_done).all(|&c| c), "every row is answered");
        for (row, (lin, nonlin)) in singles.iter().enumerate() {
            assert_eq!(l.times, if final_only { 1 } else { lin.len() });
            for k in 0..4 {
                assert!(same_bits(&l.series(k, row), &run_series(lin, k, l.times)), "linear, row {row}, output {k}");
                assert!(same_bits(&e.series(k, row), &run_series(nonlin, k, e.times)), "exact, row {row}, output {k}");
            }
        }
    }
    let superposed = SuperposedBatch::new(&p).unwrap();
    let mut s = BatchRows::new(rows.len(), superposed.times());
    let mut done = vec![false; rows.len()];
    superposed.run(path, &params, s.out(), &mut done).unwrap();
    assert!(done.iter().all(|&c| c), "every row is answered");
    let mut worst: f64 = 0.0;
    for (row, (lin, _)) in singles.iter().enumerate() {
        for k in 0..4 {
            let (batch, single) = (s.series(k, row)[0], run_series(lin, k, 1)[0]);
            if row == 0 {
                assert!(same_bits(&[batch], &[single]), "superposed, no sensor errors, output {k}");
                continue;
            }
            let relative = (batch - single).norm() / single.norm();
            assert!(relative < 2e-12, "superposed, row {row}, output {k}: {relative:e}");
            worst = worst.max(relative);
        }
    }
    eprintln!("superposed under J2: worst relative difference {worst:.2e}");
}
