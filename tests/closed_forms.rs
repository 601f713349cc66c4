//! The error model against closed forms: each test pins a number to something independent of the
//! code under test.
mod common;

use nalgebra::Vector3;
use sins::model::dcm_from_angles;
use sins::units::DEG;
use sins::{
    AttitudeError, AttitudeExtraction, BodyInputs, Flight, Gravity, InitialAttitude, Problem, Segment, Segments,
    TriadErrors,
};
use std::f64::consts::PI;

fn segments(pieces: &[(f64, [f64; 3], [f64; 3])]) -> Flight {
    let pieces: Vec<Segment> = pieces
        .iter()
        .map(|(d, a, w)| Segment {
            duration_s: *d,
            inputs: BodyInputs { accel_m_s2: (*a).into(), rate_rad_s: (*w).into() },
        })
        .collect();
    Flight::Segments(Segments::new(&pieces).unwrap())
}

#[test]
fn constant_accelerometer_bias_without_rotation_or_gravity() {
    // W = const, omega = 0, mu = 0: dV = A0 b t and dR = A0 b t^2 / 2 (eq. (8) with dA = 0, G = 0).
    let angles = Vector3::new(30.0 * DEG, 20.0 * DEG, 10.0 * DEG);
    let mut p = Problem::new(segments(&[(40.0, [0.0; 3], [0.0; 3])]), 40.0, 0.1);
    p.gravity = Gravity::OFF;
    p.attitude = InitialAttitude::Angles(angles);
    let bias = Vector3::new(0.01, -0.02, 0.03);
    p.accelerometer = TriadErrors::accelerometer(bias.into(), [0.0; 3], [0.0; 6]);
    let h = p.run_linear().unwrap();
    let a0 = dcm_from_angles(&angles);
    for i in 0..h.len() {
        let t = h.t_s[i];
        let (dv, dr) = (a0 * bias * t, a0 * bias * t * t / 2.0);
        assert!((h.dv_m_s[i] - dv).norm() <= 1e-9 * dv.norm().max(1e-300), "dV at t = {t}");
        assert!((h.dr_m[i] - dr).norm() <= 1e-9 * dr.norm().max(1e-300), "dR at t = {t}");
    }
    assert_eq!(h.t_s.last(), Some(&40.0));
}

/// Pitch program from 80 deg to -20 deg at a constant rate about body Z (a turn of D = -100 deg), a
/// gyro scale error k: the exact pitch error is k D (docs/METHOD.md section 5).
fn pitch_turn(k: f64) -> (Problem, f64, f64) {
    let (theta0, turn, duration) = (80.0 * DEG, -100.0 * DEG, 50.0);
    let mut p = Problem::new(segments(&[(duration, [0.0; 3], [0.0, 0.0, turn / duration])]), duration, 0.01);
    p.gravity = Gravity::OFF;
    p.attitude = InitialAttitude::Angles(Vector3::new(0.0, theta0, 0.0));
    p.gyro = TriadErrors { scale: Vector3::new(k, k, k), ..TriadErrors::ZERO };
    (p, theta0 + turn, k * turn)
}

#[test]
fn gyro_scale_error_in_a_pitch_turn() {
    let (mut p, theta_end, delta) = pitch_turn(0.01);

    let exact = p.run_nonlinear().unwrap();
    let last = exact.len() - 1;
    assert!((exact.dangles_rad[last].y - delta).abs() <= 1e-9 * delta.abs(), "nonlinear dtheta");

    let linear = p.run_linear().unwrap();
    assert!((linear.phi_rad[last].z - delta).abs() <= 1e-9 * delta.abs(), "linear phi_z");

    // The linear dA is exactly delta * dR_Z/dtheta, so (9) on A + dA reads asin(sin th + delta cos th):
    // it differs from delta by about tan(theta) delta^2 / 2 (-1.0032 deg instead of -1 deg here).
    let article = (theta_end.sin() + delta * theta_end.cos()).asin() - theta_end;
    let dtheta = linear.dangles_rad[last].y;
    assert!((dtheta - article).abs() <= 1e-9 * delta.abs(), "(9) on A + dA: {dtheta} vs {article}");
    let second_order = theta_end.tan() * delta * delta / 2.0;
    assert!(((dtheta - delta) - second_order).abs() < 0.05 * second_order.abs());
    assert!((dtheta / DEG - -1.0032).abs() < 5e-5, "docs/METHOD.md's -1.0032 deg: {}", dtheta / DEG);

    // Projected onto the nearest rotation, I + delta skew(z) becomes the rotation by atan(delta).
    p.attitude_extraction = AttitudeExtraction::Projected;
    let projected = p.run_linear().unwrap().dangles_rad[last].y;
    assert!((projected - delta.atan()).abs() <= 1e-9 * delta.abs());
    assert!((projected - delta).abs() < 0.05 * (dtheta - delta).abs(), "projection removes most of it");
}

#[test]
fn free_body_on_a_circular_orbit_follows_clohessy_wiltshire() {
    // W = omega = 0, geocentric frame, r = 6 771 km, 100 m radial initial error, zero velocity error.
    // In the orbit's rotating frame (x radial, y along track) the linear relative motion is
    // Clohessy-Wiltshire; dV0 = 0 in inertial axes means a rotating-frame rate ydot0 = -n x0, which
    // gives x = (2 - cos nt) x0 and y = (2 sin nt - 3 nt) x0.
    //
    // With the article's printed sign of the gravity gradient (G -> -G) the radial equation becomes
    // xddot = -2 n^2 x + ... instead of +2 n^2 x, and the model leaves this solution within the
    // period: run with G flipped in gravity.rs, this test fails with a max relative dR difference of
    // 1.49 (against 3.5e-13 with the sign of docs/METHOD.md section 4, which the project uses).
    let gravity = Gravity::geocentric();
    let r0: f64 = 6_771_000.0;
    let n = (gravity.mu_m3_s2 / r0.powi(3)).sqrt();
    let period = 2.0 * PI / n;
    let mut p = Problem::new(Flight::from_fn(|_| BodyInputs::default()), period, 1.0);
    p.gravity = gravity;
    p.position_m = Vector3::new(r0, 0.0, 0.0);
    p.velocity_m_s = Vector3::new(0.0, n * r0, 0.0);
    p.output_every = 10;
    let x0 = 100.0;
    p.initial_errors.position_m = Vector3::new(x0, 0.0, 0.0);

    let linear = p.run_linear().unwrap();
    let (mut dr_cw, mut dv_cw) = (Vec::new(), Vec::new());
    for &t in &linear.t_s {
        let (s, c) = (n * t).sin_cos();
        let (radial, along) = (Vector3::new(c, s, 0.0), Vector3::new(-s, c, 0.0));
        let (x, y) = ((2.0 - c) * x0, (2.0 * s - 3.0 * n * t) * x0);
        let (xdot, ydot) = (n * s * x0, (2.0 * c - 3.0) * n * x0);
        dr_cw.push(x * radial + y * along);
        // Inertial derivative of x e_r + y e_t, with de_r/dt = n e_t and de_t/dt = -n e_r.
        dv_cw.push((xdot - n * y) * radial + (ydot + n * x) * along);
    }
    let dr_difference = common::max_relative_difference(&linear.dr_m, &dr_cw);
    let dv_difference = common::max_relative_difference(&linear.dv_m_s, &dv_cw);
    assert!(dr_difference <= 1e-8, "dR vs CW: {dr_difference:e}");
    assert!(dv_difference <= 1e-8, "dV vs CW: {dv_difference:e}");

    let exact = p.run_nonlinear().unwrap();
    let nonlinear_difference = common::max_relative_difference(&linear.dr_m, &exact.dr_m);
    assert!(nonlinear_difference <= 1e-3, "linear vs two nonlinear orbits: {nonlinear_difference:e}");
}

#[test]
fn zero_errors_give_exactly_zero_errors() {
    let mut p = Problem::new(common::tumbling_flight(), 30.0, 0.01);
    p.attitude = InitialAttitude::Angles(Vector3::new(0.3, 0.5, -0.2));
    p.velocity_m_s = Vector3::new(100.0, 200.0, 0.0);
    for h in [p.run_linear().unwrap(), p.run_nonlinear().unwrap()] {
        for series in [&h.dr_m, &h.dv_m_s, &h.dangles_rad, &h.phi_rad] {
            assert!(series.iter().all(|v| *v == Vector3::zeros()));
        }
    }
}

#[test]
fn initial_attitude_error_as_angles_or_rotation() {
    // A rotation phi0 about inertial Y with yaw = 0, pitch = roll = 0 is a pure yaw error: A0' =
    // R_Y(phi) A0, so both forms give the same start and the same errors.
    let mut p = Problem::new(common::tumbling_flight(), 5.0, 0.01);
    p.initial_errors.attitude = AttitudeError::Angles(Vector3::new(0.5 * DEG, 0.0, 0.0));
    let by_angles = p.run_linear().unwrap();
    p.initial_errors.attitude = AttitudeError::Rotation(Vector3::new(0.0, 0.5 * DEG, 0.0));
    let by_rotation = p.run_linear().unwrap();
    assert!(common::max_relative_difference(&by_rotation.dr_m, &by_angles.dr_m) < 1e-12);
    assert!((by_angles.dangles_rad[0].x - 0.5 * DEG).abs() < 1e-15);
}
