//! The sensitivities `S(t)` of the error model (8): `S p` must be `Problem::run_linear` for any
//! parameter set (RK4 of a linear system is linear, so to rounding), and the budget built on them
//! must add up where the model is linear and show where it is not.
use nalgebra::Vector3;
use sins::analysis::{budget, influence_coefficients, Budget};
use sins::run::{
    linear_parameters, source_names, ArticleParameters, AttitudeParametrization, ParameterMap, Sensitivity, COMPONENTS,
};
use sins::units::{ARCMIN, DEG, DEG_PER_H};
use sins::{
    AttitudeError, AttitudeExtraction, BodyInputs, ErrorHistory, Flight, InitialAttitude, Problem, TriadErrors,
};

/// A small deterministic generator (`SplitMix64`), so the test needs no random-number crate.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        #[allow(clippy::cast_precision_loss)]
        let u = (z >> 11) as f64 / (1u64 << 53) as f64;
        2.0 * u - 1.0
    }
    fn vec3(&mut self, scale: f64) -> [f64; 3] {
        [self.next() * scale, self.next() * scale, self.next() * scale]
    }
    fn phi(&mut self, scale: f64) -> [f64; 6] {
        [0; 6].map(|_| self.next() * scale)
    }
}

/// A flight that rotates about all three axes and accelerates, with gravity of the launch-centred
/// frame and a start away from the singular pitch.
fn tumbling_problem() -> Problem {
    let flight = Flight::from_fn(|t| BodyInputs {
        accel_m_s2: Vector3::new(25.0 + 3.0 * (0.3 * t).sin(), 2.0 * (0.2 * t).cos(), -1.5 + 0.5 * (0.7 * t).sin()),
        rate_rad_s: Vector3::new(0.05 * (0.5 * t).sin(), 0.03 + 0.01 * (0.4 * t).cos(), -0.04 * (0.1 * t).cos()),
    });
    let mut p = Problem::new(flight, 40.0, 0.02);
    p.output_every = 7; // 2000 steps: the last output row is a partial stride
    p.attitude = InitialAttitude::Angles(Vector3::new(0.2, 0.6, -0.4));
    p.velocity_m_s = Vector3::new(30.0, 50.0, -5.0);
    p
}

fn random_errors(base: &Problem, rng: &mut SplitMix, attitude: AttitudeParametrization) -> Problem {
    let mut p = base.clone();
    p.accelerometer = TriadErrors::accelerometer(rng.vec3(0.05), rng.vec3(0.02), rng.phi(5.0));
    p.gyro = TriadErrors::gyro(rng.vec3(50.0), rng.vec3(0.02), rng.phi(5.0));
    p.initial_errors.position_m = Vector3::from(rng.vec3(100.0));
    p.initial_errors.velocity_m_s = Vector3::from(rng.vec3(2.0));
    let d = Vector3::from(rng.vec3(0.5 * DEG));
    p.initial_errors.attitude = match attitude {
        AttitudeParametrization::Angles => AttitudeError::Angles(d),
        AttitudeParametrization::Rotation => AttitudeError::Rotation(d),
    };
    p
}

/// Largest |a - b| over a series, divided by the largest |b|.
fn relative(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    let scale = b.iter().map(Vector3::norm).fold(0.0, f64::max);
    a.iter().zip(b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max) / scale
}

fn compare(from_s: &ErrorHistory, direct: &ErrorHistory) -> [f64; 4] {
    assert_eq!(from_s.t_s, direct.t_s);
    assert_eq!(from_s.r_m, direct.r_m, "the nominal is integrated alongside, bit for bit");
    assert_eq!(from_s.accel_m_s2, direct.accel_m_s2);
    [
        relative(&from_s.dr_m, &direct.dr_m),
        relative(&from_s.dv_m_s, &direct.dv_m_s),
        relative(&from_s.dangles_rad, &direct.dangles_rad),
        relative(&from_s.phi_rad, &direct.phi_rad),
    ]
}

#[test]
fn s_times_p_is_run_linear_for_random_parameter_sets() {
    let base = tumbling_problem();
    let sensitivity = Sensitivity::compute(&base).unwrap();
    let mut rng = SplitMix(2018);
    let mut worst = 0.0_f64;
    for k in 0..6 {
        let attitude = if k % 2 == 0 { AttitudeParametrization::Angles } else { AttitudeParametrization::Rotation };
        let mut problem = random_errors(&base, &mut rng, attitude);
        if k == 4 {
            problem.attitude_extraction = AttitudeExtraction::Projected;
        }
        if k == 5 {
            problem.duration_s = 39.99; // a shorter last step
        }
        let s = if k >= 4 { Sensitivity::compute(&problem).unwrap() } else { sensitivity.clone() };
        let direct = problem.run_linear().unwrap();
        // Through p as the run forms it, and through the article's parameters mapped exactly.
        let from_p = s.history(&linear_parameters(&problem));
        let from_x = s.history_of(&ArticleParameters::from_problem(&problem));
        for (how, h) in [("p", &from_p), ("article parameters", &from_x)] {
            let errors = compare(h, &direct);
            for (name, e) in ["dR", "dV", "angles (9)", "phi"].iter().zip(errors) {
                assert!(e < 1e-9, "set {k} via {how}: {name} differs by {e:e} relative");
                worst = worst.max(e);
            }
        }
    }
    println!("worst relative difference of S p from run_linear: {worst:e}");
}

#[test]
fn sensitivities_do_not_depend_on_the_problems_own_errors() {
    let base = tumbling_problem();
    let mut rng = SplitMix(7);
    let other = random_errors(&base, &mut rng, AttitudeParametrization::Angles);
    let (a, b) = (Sensitivity::compute(&base).unwrap(), Sensitivity::compute(&other).unwrap());
    assert_eq!(a.matrices, b.matrices);
}

#[test]
#[allow(clippy::many_single_char_names)]
fn bias_sensitivity_of_a_straight_flight_is_the_closed_form() {
    // No rotation, no gravity: dV = A b t, dR = A b t^2 / 2 for an accelerometer bias, and a gyro
    // bias b_g gives dA = A skew(b_g) t, dV = A skew(b_g) W t^2 / 2.
    let w = Vector3::new(20.0, 0.0, 0.0);
    let mut p =
        Problem::new(Flight::from_fn(move |_| BodyInputs { accel_m_s2: w, rate_rad_s: Vector3::zeros() }), 10.0, 0.1);
    p.gravity = sins::Gravity::OFF;
    p.attitude = InitialAttitude::Angles(Vector3::new(0.0, 0.3, 0.0));
    let s = Sensitivity::compute(&p).unwrap();
    let (row, t) = (s.last(), 10.0);
    let a = p.initial_dcm();
    let m = &s.matrices[row];
    for i in 0..3 {
        let col = m.column(i); // b_a,i
        assert!((col.fixed_rows::<3>(0) - a.column(i) * t).norm() < 1e-12);
        assert!((col.fixed_rows::<3>(3) - a.column(i) * t * t / 2.0).norm() < 1e-10);
        let g = m.column(12 + i); // b_g,i
        let e = Vector3::ith(i, 1.0);
        let expected_dv = a * e.cross(&w) * t * t / 2.0;
        assert!((g.fixed_rows::<3>(0) - expected_dv).norm() < 1e-10, "{i}");
    }
}

#[test]
fn budget_sums_to_the_total_where_the_model_is_linear() {
    let mut problem = tumbling_problem();
    problem.accelerometer = TriadErrors::accelerometer([0.01; 3], [0.01; 3], [1.0; 6]);
    problem.gyro = TriadErrors::gyro([1.0; 3], [0.01; 3], [1.0; 6]);
    problem.initial_errors.position_m = Vector3::new(10.0, -5.0, 3.0);
    problem.initial_errors.velocity_m_s = Vector3::new(0.1, 0.2, -0.1);
    problem.initial_errors.attitude = AttitudeError::Angles(Vector3::new(0.1 * DEG, -0.2 * DEG, 0.05 * DEG));
    let b: Budget = budget(&problem, None).unwrap();
    assert_eq!(b.sources.len(), 33);
    assert_eq!(b.sources[6], "accelerometer.nonorthogonality.phi1");
    assert_eq!(b.sources[32], "initial.attitude.gamma");
    let direct = problem.run_linear().unwrap();
    let last = direct.len() - 1;
    let total = direct.row(last);
    for c in 0..12 {
        let reference = total[1 + c];
        assert!((b.total[c] - reference).abs() <= 1e-9 * reference.abs().max(1e-12), "{}", COMPONENTS[c]);
    }
    // dR and dV are linear in p, so the sum misses the total only by the (1 + k) phi products and
    // the joint initial attitude error: small, not zero.
    for (c, name) in COMPONENTS.iter().enumerate().take(6) {
        let gap = (b.sum[c] - b.total[c]).abs() / b.total[c].abs();
        assert!(gap < 2e-2, "{name}: sum {} total {}", b.sum[c], b.total[c]);
    }
    // Without non-orthogonality and with a single initial attitude component, superposition of
    // dR, dV and phi is exact; the angles (9) still miss by second order.
    let mut linear = problem.clone();
    linear.accelerometer.nonorthogonality_rad = [0.0; 6];
    linear.gyro.nonorthogonality_rad = [0.0; 6];
    linear.initial_errors.attitude = AttitudeError::Angles(Vector3::new(0.0, 0.2 * DEG, 0.0));
    let b = budget(&linear, None).unwrap();
    for c in (0..6).chain(9..12) {
        assert!(
            (b.sum[c] - b.total[c]).abs() <= 1e-9 * b.total[c].abs(),
            "{}: {} vs {}",
            COMPONENTS[c],
            b.sum[c],
            b.total[c]
        );
    }
    // Ranked by magnitude, and the groups are present.
    let ranked = b.ranked(0);
    assert!(ranked.windows(2).all(|w| w[0].1.abs() >= w[1].1.abs()));
    assert_eq!(b.groups.len(), 9);
    let mut csv = Vec::new();
    b.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "source,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma,phi_x,phi_y,phi_z");
    assert_eq!(lines.len(), 1 + 33 + 2);
    assert!(lines[1].starts_with("accelerometer.bias.x,"));
    assert!(lines[34].starts_with("sum,") && lines[35].starts_with("total,"));
}

#[test]
fn influence_coefficients_are_per_engineering_unit() {
    let problem = tumbling_problem();
    let table = influence_coefficients(&problem, None).unwrap();
    assert_eq!(table.units[12], "deg/h");
    assert_eq!(table.units[3], "ppm");
    // A 1 deg/h gyro bias on z, alone: its linear run divided by 1 deg/h.
    let mut one = problem.clone();
    one.gyro.bias = Vector3::new(0.0, 0.0, DEG_PER_H);
    let h = one.run_linear().unwrap();
    let last = h.len() - 1;
    let coefficient = table.coefficients[14];
    for c in 0..6 {
        let direct = h.row(last)[1 + c];
        assert!((coefficient[c] - direct).abs() <= 1e-9 * direct.abs().max(1e-9), "{}", COMPONENTS[c]);
    }
    // Non-orthogonality per arcmin.
    let mut one = problem.clone();
    one.accelerometer.nonorthogonality_rad[2] = ARCMIN;
    let h = one.run_linear().unwrap();
    assert!((table.coefficients[8][0] - h.dr_m[last].x).abs() <= 1e-9 * h.dr_m[last].x.abs());
    let mut csv = Vec::new();
    table.write_csv(&mut csv).unwrap();
    assert!(String::from_utf8(csv).unwrap().starts_with("source,unit,dx,"));
}

#[test]
fn budget_time_is_the_nearest_output_row_and_bad_times_are_refused() {
    let problem = tumbling_problem();
    let b = budget(&problem, Some(20.0)).unwrap();
    assert!((b.t_s - 20.02).abs() < 1e-9 || (b.t_s - 19.88).abs() < 1e-9, "{}", b.t_s);
    assert!(budget(&problem, Some(41.0)).is_err());
    assert!(budget(&problem, Some(f64::NAN)).is_err());
}

#[test]
fn source_names_follow_the_articles_parameters() {
    let names = source_names(AttitudeParametrization::Angles);
    assert_eq!(names[0], "accelerometer.bias.x");
    assert_eq!(names[4], "accelerometer.scale.y");
    assert_eq!(names[8], "accelerometer.nonorthogonality.phi3");
    assert_eq!(names[14], "gyro.bias.z");
    assert_eq!(names[15], "gyro.scale.x");
    assert_eq!(names[23], "gyro.nonorthogonality.phi6");
    assert_eq!(names[24], "initial.position.x");
    assert_eq!(names[29], "initial.velocity.z");
    assert_eq!(&names[30..], &["initial.attitude.psi", "initial.attitude.theta", "initial.attitude.gamma"]);
    let map = ParameterMap::new(&tumbling_problem());
    assert!((map.a0 - tumbling_problem().initial_dcm()).norm() < 1e-15);
}
