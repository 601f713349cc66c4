//! Flights given as trajectories (docs/METHOD.md section 9): the derived sensor truth against closed
//! forms, the closure of the navigation equations driven by it, and the bad inputs.
mod common;

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use sins::flight::{AttitudeSamples, Trajectory, TrajectoryFlight};
use sins::model::MU_EARTH_M3_S2;
use sins::model::{angles_from_dcm, dcm_from_angles, rotation_log};
use sins::{BodyInputs, Flight, Gravity, InitialAttitude, Problem, SinsError};
use std::f64::consts::PI;
use std::fmt::Write;
use std::sync::Arc;

/// A circular orbit of radius 7000 km in the X-Z plane of a geocentric frame, the body locked to
/// it: X along the velocity, Y up (radial), Z = X x Y (the inertial Y axis). Its body rate is
/// `(0, 0, -n)`; its pitch stays 0, far from the singularity of eq. (2).
struct Orbit {
    radius_m: f64,
    rate_rad_s: f64,
}

impl Orbit {
    fn new() -> Self {
        let radius_m = 7.0e6;
        Self { radius_m, rate_rad_s: (MU_EARTH_M3_S2 / radius_m.powi(3)).sqrt() }
    }
    fn quarter_s(&self) -> f64 {
        0.5 * PI / self.rate_rad_s
    }
    fn position_m(&self, t: f64) -> Vector3<f64> {
        let (s, c) = (self.rate_rad_s * t).sin_cos();
        self.radius_m * Vector3::new(c, 0.0, s)
    }
    fn dcm(&self, t: f64) -> Matrix3<f64> {
        let (s, c) = (self.rate_rad_s * t).sin_cos();
        let (along, up) = (Vector3::new(-s, 0.0, c), Vector3::new(c, 0.0, s));
        Matrix3::from_columns(&[along, up, along.cross(&up)])
    }
    /// Samples every `dt` s over a quarter orbit, the attitude as quaternions (`angles` false) or
    /// angles of eq. (2).
    fn trajectory(&self, intervals: usize, angles: bool) -> Trajectory {
        let dt = self.quarter_s() / intervals as f64;
        let t: Vec<f64> = (0..=intervals).map(|k| k as f64 * dt).collect();
        let r: Vec<[f64; 3]> = t.iter().map(|&t| self.position_m(t).into()).collect();
        if angles {
            let a: Vec<[f64; 3]> = t.iter().map(|&t| angles_from_dcm(&self.dcm(t)).into()).collect();
            Trajectory::new(&t, &r, AttitudeSamples::AnglesRad(&a)).unwrap()
        } else {
            let q: Vec<[f64; 4]> = t.iter().map(|&t| quaternion(&self.dcm(t))).collect();
            Trajectory::new(&t, &r, AttitudeSamples::Quaternions(&q)).unwrap()
        }
    }
}

fn quaternion(a: &Matrix3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_matrix(a);
    [q.w, q.i, q.j, q.k]
}

/// The largest position gap (m) and attitude gap (rad) between a run's nominal and `truth` at its
/// output times.
fn gaps(p: &Problem, truth_r: impl Fn(f64) -> Vector3<f64>, truth_a: impl Fn(f64) -> Matrix3<f64>) -> (f64, f64) {
    let h = p.run_linear().unwrap();
    let (mut dr, mut da) = (0.0_f64, 0.0_f64);
    for i in 0..h.len() {
        let t = h.t_s[i];
        dr = dr.max((h.r_m[i] - truth_r(t)).norm());
        da = da.max(rotation_log(&(truth_a(t).transpose() * dcm_from_angles(&h.angles_rad[i]))).norm());
    }
    (dr, da)
}

#[test]
fn free_fall_on_a_circular_orbit_has_zero_specific_force_and_the_orbital_rate() {
    let orbit = Orbit::new();
    for angles in [false, true] {
        let flight =
            TrajectoryFlight { trajectory: Arc::new(orbit.trajectory(14_570, angles)), gravity: Gravity::geocentric() };
        let (mut w_max, mut rate_gap) = (0.0_f64, 0.0_f64);
        let mut cursor = 0;
        // Between samples (the fit's worst places) and on them, over the whole quarter.
        for k in 0..=2000 {
            let t = orbit.quarter_s() * f64::from(k) / 2000.0 * 0.999_93;
            let inputs = flight.inputs(&mut cursor, t);
            w_max = w_max.max(inputs.accel_m_s2.norm());
            rate_gap = rate_gap.max((inputs.rate_rad_s - Vector3::new(0.0, 0.0, -orbit.rate_rad_s)).norm());
        }
        println!(
            "orbit ({}): max |W| = {w_max:.3e} m/s^2, max |omega - (0,0,-n)| = {rate_gap:.3e} rad/s",
            if angles { "angles" } else { "quaternions" }
        );
        assert!(w_max < 1e-6, "W = {w_max:e}");
        assert!(rate_gap < 1e-9 * orbit.rate_rad_s, "omega gap {rate_gap:e}");
    }
}

#[test]
fn a_quarter_orbit_closes_at_10_hz_and_the_gap_falls_at_the_fits_order() {
    let orbit = Orbit::new();
    let run = |intervals: usize| {
        let trajectory = Arc::new(orbit.trajectory(intervals, false));
        let dt = orbit.quarter_s() / intervals as f64;
        let p = Problem::from_trajectory(trajectory, Gravity::geocentric(), orbit.quarter_s(), dt);
        gaps(&p, |t| orbit.position_m(t), |t| orbit.dcm(t))
    };
    let (dr, da) = run(14_570);
    println!("quarter orbit at ~10 Hz: position gap {dr:.3e} m, attitude gap {da:.3e} rad");
    assert!(dr < 1e-3, "closure {dr:e} m");
    let series: Vec<(usize, (f64, f64))> = [32, 64, 128, 256].into_iter().map(|n| (n, run(n))).collect();
    for pair in series.windows(2) {
        let ((n0, (r0, a0)), (n1, (r1, a1))) = (pair[0], pair[1]);
        println!(
            "samples {n0} -> {n1}: position gap {r0:.3e} -> {r1:.3e} m (ratio {:.2}), attitude {a0:.3e} -> {a1:.3e} rad (ratio {:.2})",
            r0 / r1,
            a0 / a1
        );
        // Fourth order (the fit's R'' and RK4): 16 per halving; 12 leaves room for the
        // pre-asymptotic range.
        assert!(r0 / r1 > 12.0, "position ratio {}", r0 / r1);
    }
}

/// A helix about the inertial Y axis (radius 1 km, 0.1 rad/s, climbing 20 m/s) with a constant-rate
/// pitch (0.1 rad/s) and roll (0.2 rad/s) through eq. (2): `omega = (p, q sin gamma, q cos gamma)`.
struct Helix;

impl Helix {
    const RADIUS_M: f64 = 1000.0;
    const TURN_RAD_S: f64 = 0.1;
    const CLIMB_M_S: f64 = 20.0;
    const PITCH_RAD_S: f64 = 0.1;
    const ROLL_RAD_S: f64 = 0.2;

    fn position_m(t: f64) -> Vector3<f64> {
        let (s, c) = (Self::TURN_RAD_S * t).sin_cos();
        Vector3::new(Self::RADIUS_M * c, Self::CLIMB_M_S * t, Self::RADIUS_M * s)
    }
    fn velocity_m_s(t: f64) -> Vector3<f64> {
        let (s, c) = (Self::TURN_RAD_S * t).sin_cos();
        Vector3::new(-Self::RADIUS_M * Self::TURN_RAD_S * s, Self::CLIMB_M_S, Self::RADIUS_M * Self::TURN_RAD_S * c)
    }
    fn accel_m_s2(t: f64) -> Vector3<f64> {
        let (s, c) = (Self::TURN_RAD_S * t).sin_cos();
        -Self::RADIUS_M * Self::TURN_RAD_S.powi(2) * Vector3::new(c, 0.0, s)
    }
    fn angles_rad(t: f64) -> Vector3<f64> {
        Vector3::new(0.3, 0.2 + Self::PITCH_RAD_S * t, -0.4 + Self::ROLL_RAD_S * t)
    }
    fn inputs(t: f64) -> BodyInputs {
        let a = dcm_from_angles(&Self::angles_rad(t));
        let r = Self::position_m(t);
        let gamma = Self::angles_rad(t)[2];
        BodyInputs {
            accel_m_s2: a.transpose() * (Self::accel_m_s2(t) - Gravity::default().acceleration(&r)),
            rate_rad_s: Vector3::new(
                Self::ROLL_RAD_S,
                Self::PITCH_RAD_S * gamma.sin(),
                Self::PITCH_RAD_S * gamma.cos(),
            ),
        }
    }
    fn trajectory(duration_s: u32, hz: u32) -> Trajectory {
        let t: Vec<f64> = (0..=duration_s * hz).map(|k| f64::from(k) / f64::from(hz)).collect();
        let r: Vec<[f64; 3]> = t.iter().map(|&t| Self::position_m(t).into()).collect();
        let a: Vec<[f64; 3]> = t.iter().map(|&t| Self::angles_rad(t).into()).collect();
        Trajectory::new(&t, &r, AttitudeSamples::AnglesRad(&a)).unwrap()
    }
}

#[test]
fn a_helix_with_constant_rate_roll_and_pitch_gives_its_closed_form_inputs() {
    let flight = TrajectoryFlight { trajectory: Arc::new(Helix::trajectory(30, 10)), gravity: Gravity::default() };
    let (mut w_gap, mut rate_gap) = (0.0_f64, 0.0_f64);
    let mut cursor = 0;
    for k in 0..=3000 {
        // Quarter and three-quarter points between the samples, and the samples themselves.
        let t = 0.025 * f64::from(k) * 0.4;
        let (got, want) = (flight.inputs(&mut cursor, t), Helix::inputs(t));
        w_gap = w_gap.max((got.accel_m_s2 - want.accel_m_s2).norm() / want.accel_m_s2.norm());
        rate_gap = rate_gap.max((got.rate_rad_s - want.rate_rad_s).norm() / want.rate_rad_s.norm());
    }
    println!("helix at 10 Hz: W relative gap {w_gap:.3e}, omega relative gap {rate_gap:.3e}");
    assert!(w_gap < 1e-6 && rate_gap < 1e-6, "W {w_gap:e}, omega {rate_gap:e}");
    let x0 = flight.trajectory.initial_state();
    assert!((x0.v_m_s - Helix::velocity_m_s(0.0)).norm() < 1e-6 * Helix::velocity_m_s(0.0).norm());
    assert!((x0.a - dcm_from_angles(&Helix::angles_rad(0.0))).norm() < 1e-12);
}

#[test]
fn linear_errors_along_a_trajectory_equal_those_of_the_same_flight_given_as_inputs() {
    let (duration_s, step_s) = (30, 0.05);
    let (accelerometer, gyro) = common::article_triads();
    let mut from_trajectory = Problem::from_trajectory(
        Arc::new(Helix::trajectory(duration_s, 10)),
        Gravity::default(),
        f64::from(duration_s),
        step_s,
    );
    let mut closed_form = Problem::new(Flight::from_fn(Helix::inputs), f64::from(duration_s), step_s);
    closed_form.position_m = Helix::position_m(0.0);
    closed_form.velocity_m_s = Helix::velocity_m_s(0.0);
    closed_form.attitude = InitialAttitude::Angles(Helix::angles_rad(0.0));
    for p in [&mut from_trajectory, &mut closed_form] {
        p.accelerometer = accelerometer;
        p.gyro = gyro;
    }
    let (a, b) = (from_trajectory.run_linear().unwrap(), closed_form.run_linear().unwrap());
    let dr = common::max_relative_difference(&a.dr_m, &b.dr_m);
    let dv = common::max_relative_difference(&a.dv_m_s, &b.dv_m_s);
    let phi = common::max_relative_difference(&a.phi_rad, &b.phi_rad);
    println!("helix linear errors, trajectory vs closed form: dR {dr:.3e}, dV {dv:.3e}, phi {phi:.3e} (relative)");
    assert!(dr < 1e-6 && dv < 1e-6 && phi < 1e-6, "dR {dr:e}, dV {dv:e}, phi {phi:e}");
}

#[test]
fn bad_trajectories_are_refused_naming_the_sample() {
    let t: Vec<f64> = (0..8).map(f64::from).collect();
    let r = vec![[0.0; 3]; 8];
    let q = vec![[1.0, 0.0, 0.0, 0.0]; 8];
    let short = Trajectory::new(&t[..5], &r[..5], AttitudeSamples::Quaternions(&q[..5]));
    assert!(matches!(short, Err(SinsError::Invalid { ref reason, .. }) if reason.contains("at least 6")), "{short:?}");
    let mut back = t.clone();
    back[4] = 2.5;
    assert_eq!(
        Trajectory::new(&back, &r, AttitudeSamples::Quaternions(&q)),
        Err(SinsError::TimeNotIncreasing { row: 4, t_s: 2.5, previous_s: 3.0 })
    );
    let mut long = q.clone();
    long[6] = [1.001, 0.0, 0.0, 0.0];
    match Trajectory::new(&t, &r, AttitudeSamples::Quaternions(&long)) {
        Err(SinsError::OutOfRange { field, value, .. }) => {
            assert!(field == "flight.quaternion[6]" && (value - 1.001).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    let p = Problem::from_trajectory(
        Arc::new(Trajectory::new(&t, &r, AttitudeSamples::Quaternions(&q)).unwrap()),
        Gravity::OFF,
        5.0,
        0.1,
    );
    let mut other_gravity = p.clone();
    other_gravity.gravity = Gravity::default();
    assert!(matches!(other_gravity.validate(), Err(SinsError::Invalid { ref field, .. }) if field == "gravity"));
    assert!(p.validate().is_ok());
}

/// A scratch folder for one test's files.
fn folder(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("sins-trajectory-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The helix at 10 Hz over 30 s as CSV rows: angles in degrees, or quaternions with velocities.
fn helix_csv(quaternions: bool) -> String {
    let mut text = if quaternions {
        "# a helix\nt_s,x_m,y_m,z_m,q0,q1,q2,q3,vx_m_s,vy_m_s,vz_m_s\n".to_owned()
    } else {
        "t_s,x_m,y_m,z_m,psi_deg,theta_deg,gamma_deg\n".to_owned()
    };
    for k in 0..=300 {
        let t = f64::from(k) / 10.0;
        let (r, a) = (Helix::position_m(t), Helix::angles_rad(t));
        if quaternions {
            let q = quaternion(&dcm_from_angles(&a));
            let v = Helix::velocity_m_s(t);
            writeln!(
                text,
                "{t:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
                r.x, r.y, r.z, q[0], q[1], q[2], q[3], v.x, v.y, v.z
            )
            .unwrap();
        } else {
            let d = a.map(f64::to_degrees);
            writeln!(text, "{t:?},{:?},{:?},{:?},{:?},{:?},{:?}", r.x, r.y, r.z, d.x, d.y, d.z).unwrap();
        }
    }
    text
}

const HELIX_SCENARIO: &str = "duration_s = 30.0\nstep_s = 0.05\n[flight]\ntrajectory_csv = \"traj.csv\"\n\
                              [gyro]\nscale = [0.01, 0.01, 0.01]\n[accelerometer]\nbias_m_s2 = [0.01, 0.0, 0.0]\n";

#[test]
fn a_scenario_reads_a_trajectory_csv_and_reports_its_closure() {
    let dir = folder("scenario");
    for quaternions in [false, true] {
        std::fs::write(dir.join("traj.csv"), helix_csv(quaternions)).unwrap();
        std::fs::write(dir.join("s.toml"), HELIX_SCENARIO).unwrap();
        let p = sins::Scenario::from_file(dir.join("s.toml")).unwrap().to_problem().unwrap();
        // The nominal initial state is the trajectory's (the given velocity when there is one).
        assert!((p.position_m - Helix::position_m(0.0)).norm() < 1e-9);
        assert!((p.velocity_m_s - Helix::velocity_m_s(0.0)).norm() < 1e-6);
        assert!((p.initial_dcm() - dcm_from_angles(&Helix::angles_rad(0.0))).norm() < 1e-12);
        let h = p.run_linear().unwrap();
        let closure = h.closure.expect("a trajectory run reports its closure");
        println!("helix from CSV ({}): closure {closure:?}", if quaternions { "quaternions" } else { "angles" });
        assert!(closure.max_position_gap_m < 1e-4 && closure.max_attitude_gap_rad < 1e-8, "{closure:?}");
        assert!(h.warnings.iter().all(|w| !w.contains("trajectory")), "{:?}", h.warnings);
        // The same errors as the closed-form flight.
        let mut closed_form = Problem::new(Flight::from_fn(Helix::inputs), 30.0, 0.05);
        closed_form.position_m = Helix::position_m(0.0);
        closed_form.velocity_m_s = Helix::velocity_m_s(0.0);
        closed_form.attitude = InitialAttitude::Angles(Helix::angles_rad(0.0));
        closed_form.accelerometer = p.accelerometer;
        closed_form.gyro = p.gyro;
        let b = closed_form.run_linear().unwrap();
        assert!(b.closure.is_none() && closed_form.nominal_closure().unwrap().is_none());
        // The nominal alone (for batches and statistics) closes as the run's nominal does, to the bit.
        assert_eq!(p.nominal_closure().unwrap(), Some(closure));
        let dr = common::max_relative_difference(&h.dr_m, &b.dr_m);
        assert!(dr < 1e-6, "dR {dr:e}");
    }
    // A velocity that contradicts the positions: the nominal leaves the trajectory, and says so.
    let wrong = helix_csv(true).replacen(",-0.0,20.0,100.0\n", ",-0.0,20.0,101.0\n", 1);
    assert_ne!(wrong, helix_csv(true));
    std::fs::write(dir.join("traj.csv"), wrong).unwrap();
    let h = sins::Scenario::from_file(dir.join("s.toml")).unwrap().to_problem().unwrap().run_linear().unwrap();
    assert!(h.closure.unwrap().max_position_gap_m > 10.0);
    assert!(h.warnings.iter().any(|w| w.contains("leaves it by")), "{:?}", h.warnings);
    let p = sins::Scenario::from_file(dir.join("s.toml")).unwrap().to_problem().unwrap();
    assert_eq!(p.nominal_closure().unwrap(), h.closure);
    // Written out, the relative trajectory path is resolved, so the text reads back from anywhere.
    std::fs::write(dir.join("traj.csv"), helix_csv(false)).unwrap();
    let text = sins::Scenario::from_file(dir.join("s.toml")).unwrap().to_toml_string().unwrap();
    let back = sins::Scenario::from_toml_str(&text).unwrap();
    assert_eq!(back.flight.trajectory_csv.as_deref(), Some(dir.join("traj.csv").as_path()));
    assert!(back.to_problem().is_ok());
    // An [initial] section beside the trajectory is refused, naming it.
    std::fs::write(dir.join("traj.csv"), helix_csv(false)).unwrap();
    std::fs::write(dir.join("s.toml"), format!("{HELIX_SCENARIO}[initial]\nposition_m = [0.0, 0.0, 0.0]\n")).unwrap();
    match sins::Scenario::from_file(dir.join("s.toml")).unwrap().to_problem() {
        Err(SinsError::Invalid { field, .. }) => assert_eq!(field, "initial"),
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_trajectory_csvs_name_the_line_and_column() {
    let dir = folder("bad-csv");
    std::fs::write(dir.join("s.toml"), HELIX_SCENARIO).unwrap();
    let error = |csv: &str| {
        std::fs::write(dir.join("traj.csv"), csv).unwrap();
        match sins::Scenario::from_file(dir.join("s.toml")).unwrap().to_problem() {
            Err(SinsError::Csv { row, column, reason, .. }) => (row, column, reason),
            other => panic!("{other:?}"),
        }
    };
    let good = helix_csv(true);
    let lines: Vec<&str> = good.lines().collect();
    // Line 6 of the file (a comment, the header, then samples 0..): time runs back.
    let mut back = lines.clone();
    back[5] = "0.15,1.0,1.0,1.0,1.0,0.0,0.0,0.0,0.0,0.0,0.0";
    let (row, column, reason) = error(&(back.join("\n") + "\n"));
    assert_eq!((row, column.as_str()), (6, "t_s"), "{reason}");
    assert!(reason.contains("does not increase"), "{reason}");
    let (row, column, reason) = error(&(lines[..7].join("\n") + "\n"));
    assert_eq!((row, column.as_str()), (7, "-"), "{reason}");
    assert!(reason.contains("at least 6"), "{reason}");
    let mut long = lines.clone();
    long[5] = "0.3,1.0,1.0,1.0,1.001,0.0,0.0,0.0,0.0,0.0,0.0";
    let (row, column, reason) = error(&(long.join("\n") + "\n"));
    assert_eq!((row, column.as_str()), (6, "q0..q3"), "{reason}");
    assert!(reason.contains("norm"), "{reason}");
    let (row, column, reason) = error("t_s,x_m,y_m,z_m,yaw_deg,theta_deg,gamma_deg\n");
    assert_eq!((row, column.as_str()), (1, "header"), "{reason}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_inline_trajectory_is_the_same_flight_as_its_csv() {
    let t: Vec<f64> = (0..=300).map(|k| f64::from(k) / 10.0).collect();
    let r: Vec<[f64; 3]> = t.iter().map(|&t| Helix::position_m(t).into()).collect();
    let d: Vec<[f64; 3]> = t.iter().map(|&t| Helix::angles_rad(t).map(f64::to_degrees).into()).collect();
    let scenario = serde_json::json!({
        "duration_s": 30.0, "step_s": 0.05,
        "flight": {"t_s": t, "position_m": r, "attitude_deg": d},
    });
    let p = sins::Scenario::from_json_str(&scenario.to_string()).unwrap().to_problem().unwrap();
    let closure = p.run_linear().unwrap().closure.unwrap();
    assert!(closure.max_position_gap_m < 1e-4, "{closure:?}");
    // Beside sensor-truth arrays it is refused.
    let mut both = scenario.clone();
    both["flight"]["accel_m_s2"] = serde_json::json!(r);
    match sins::Scenario::from_json_str(&both.to_string()).unwrap().to_problem() {
        Err(SinsError::Invalid { field, .. }) => assert_eq!(field, "flight"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_sensor_truth_on_the_step_grid_reads_back_as_a_flight_csv() {
    let p = Problem::from_trajectory(Arc::new(Helix::trajectory(30, 10)), Gravity::default(), 29.97, 0.05);
    let truth = p.sensor_truth().unwrap();
    // 599 whole steps and a last one of 0.02 s.
    assert_eq!(truth.t_s.len(), 601);
    assert!((truth.t_s[600] - 29.97).abs() < 1e-12 && (truth.t_s[1] - 0.05).abs() < 1e-15);
    for (i, &t) in truth.t_s.iter().enumerate() {
        let want = Helix::inputs(t);
        assert!((truth.accel_m_s2[i] - want.accel_m_s2).norm() < 1e-6 * want.accel_m_s2.norm(), "t = {t}");
        assert!((truth.rate_rad_s[i] - want.rate_rad_s).norm() < 1e-6 * want.rate_rad_s.norm(), "t = {t}");
    }
    let dir = folder("imu");
    truth.to_csv_file(&dir.join("imu.csv")).unwrap();
    let table = sins::io::read_flight_csv(&dir.join("imu.csv")).unwrap();
    let flight = Flight::Table(table);
    for (i, &t) in truth.t_s.iter().enumerate() {
        let back = flight.sample(t);
        assert_eq!((back.accel_m_s2, back.rate_rad_s), (truth.accel_m_s2[i], truth.rate_rad_s[i]), "t = {t}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Gaussian draws of unit sigma, reproducible: splitmix64 into Box-Muller.
struct Gaussian(u64);

impl Gaussian {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
}

/// The quarter orbit at ~10 Hz with its positions changed by `spoil`, and the RMS of the derived
/// specific force over the pieces at u = 0, 1/4, 1/2, 3/4 (free fall: the truth is 0, so this is
/// its error), with the run's trajectory report.
fn spoiled_orbit(spoil: &mut dyn FnMut(f64) -> f64) -> (f64, sins::flight::TrajectoryFit) {
    let orbit = Orbit::new();
    let intervals = 14_570_u32;
    let dt = orbit.quarter_s() / f64::from(intervals);
    let t: Vec<f64> = (0..=intervals).map(|k| f64::from(k) * dt).collect();
    let r: Vec<[f64; 3]> = t.iter().map(|&t| orbit.position_m(t).map(&mut *spoil).into()).collect();
    let q: Vec<[f64; 4]> = t.iter().map(|&t| quaternion(&orbit.dcm(t))).collect();
    let trajectory = Arc::new(Trajectory::new(&t, &r, AttitudeSamples::Quaternions(&q)).unwrap());
    let flight = TrajectoryFlight { trajectory: Arc::clone(&trajectory), gravity: Gravity::geocentric() };
    let (mut sum, mut count, mut cursor) = (0.0, 0.0, 0);
    for k in 0..intervals {
        for u in [0.0, 0.25, 0.5, 0.75] {
            sum += flight.inputs(&mut cursor, (f64::from(k) + u) * dt).accel_m_s2.norm_squared();
            count += 1.0;
        }
    }
    let p = Problem::from_trajectory(trajectory, Gravity::geocentric(), 10.0, dt);
    (f64::sqrt(sum / count), p.trajectory_fit().expect("a trajectory flight reports its fit"))
}

/// A change of each position coordinate.
type Spoil = Box<dyn FnMut(f64) -> f64>;

#[test]
fn rounded_or_noisy_trajectory_samples_are_measured_and_warned_about() {
    let step_m = 0.01;
    let mut gaussian = Gaussian(17);
    let cases: [(&str, f64, Spoil); 3] = [
        ("clean", 0.0, Box::new(|x| x)),
        // As `%.2f` writes them: rounding to 1 cm, sigma q / sqrt(12).
        ("rounded to 1 cm", step_m / 12f64.sqrt(), Box::new(|x: f64| format!("{x:.2}").parse().unwrap())),
        ("1 cm of white noise", step_m, Box::new(move |x| x + step_m * gaussian.next())),
    ];
    for (name, sigma_m, mut spoil) in cases {
        let (w_rms, fit) = spoiled_orbit(&mut *spoil);
        let warnings = fit.warnings();
        println!(
            "orbit at 10 Hz, {name}: sample noise {:.3e} m (put in {sigma_m:.3e}), attitude {:.3e} rad, implied \
             accel noise {:.3e} m/s^2 against the measured W error {w_rms:.3e} m/s^2 (RMS), signal {:.3e} m/s^2, \
             rate noise {:.3e} rad/s",
            fit.noise.position_m,
            fit.noise.attitude_rad,
            fit.noise.accel_m_s2,
            fit.accel_signal_m_s2,
            fit.noise.rate_rad_s
        );
        // The signal: the orbit's gravity, mu / r^2 (the fit's |R''|, free fall: W = 0).
        let g = MU_EARTH_M3_S2 / 7.0e6_f64.powi(2);
        if sigma_m == 0.0 {
            assert!(warnings.is_empty(), "{warnings:?}");
            assert!(fit.noise.position_m < 1e-8 && fit.noise.accel_m_s2 < 1e-5, "{fit:?}");
            assert!((fit.accel_signal_m_s2 - g).abs() < 1e-6 * g, "{fit:?}");
        } else {
            let within_2 = |a: f64, b: f64| a / b < 2.0 && b / a < 2.0;
            assert!(within_2(fit.noise.position_m, sigma_m), "{name}: {fit:?}");
            // The implied noise against what the samples' noise did to W, measured.
            assert!(within_2(fit.noise.accel_m_s2, w_rms), "{name}: {fit:?} against {w_rms:e}");
            assert_eq!(warnings.len(), 1, "{warnings:?}");
            assert!(warnings[0].contains("flight.position_m") && warnings[0].contains("smooth"), "{warnings:?}");
        }
    }
}
