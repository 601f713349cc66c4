//! Numerical properties of the integration: the order of RK4, the orthonormality of A, and the
//! linear model (8) against the exact nonlinear error (docs/METHOD.md section 6).
mod common;

use nalgebra::Vector3;
use sins::model::orthogonality_error;
use sins::units::DEG;
use sins::{AttitudeError, InitialAttitude, Problem};

fn tumbling_problem(step_s: f64, duration_s: f64) -> Problem {
    let mut p = Problem::new(common::tumbling_flight(), duration_s, step_s);
    p.attitude = InitialAttitude::Angles(Vector3::new(0.2, 1.2, -0.4));
    let (accelerometer, gyro) = common::article_triads();
    p.accelerometer = accelerometer;
    p.gyro = gyro;
    p.initial_errors.attitude = AttitudeError::Angles(Vector3::new(0.1 * DEG, -0.05 * DEG, 0.2 * DEG));
    p
}

#[test]
fn halving_the_step_divides_the_error_by_sixteen() {
    let duration = 20.0;
    let final_state = |h: f64| tumbling_problem(h, duration).final_linear_state().unwrap();
    let (reference_nominal, reference) = final_state(0.002);
    let error = |h: f64| {
        let (nominal, e) = final_state(h);
        ((e.dr_m - reference.dr_m).norm(), (e.da - reference.da).norm(), (nominal.r_m - reference_nominal.r_m).norm())
    };
    let (coarse, fine) = (error(0.2), error(0.1));
    for (name, c, f) in [("dR", coarse.0, fine.0), ("dA", coarse.1, fine.1), ("nominal R", coarse.2, fine.2)] {
        let ratio = c / f;
        assert!((15.0..=17.0).contains(&ratio), "{name}: error ratio {ratio} (errors {c:e}, {f:e})");
    }
}

#[test]
fn the_attitude_matrix_stays_orthonormal() {
    // 60 s of rotation at several rad/s-scale rates with h = 10 ms.
    let mut p = Problem::new(
        sins::Flight::from_fn(|t| sins::BodyInputs {
            accel_m_s2: Vector3::new(10.0, 0.0, 0.0),
            rate_rad_s: Vector3::new(0.5 * (0.3 * t).sin(), -0.3, 0.4 * (0.2 * t).cos()),
        }),
        60.0,
        0.01,
    );
    p.attitude = InitialAttitude::Angles(Vector3::new(0.7, -0.3, 2.0));
    let (nominal, _) = p.final_linear_state().unwrap();
    let drift = orthogonality_error(&nominal.a);
    assert!(drift <= 1e-9, "|A^T A - I| = {drift:e}");
}

#[test]
fn linear_model_matches_the_exact_error_to_second_order() {
    let p = tumbling_problem(0.01, 60.0);
    let relative_difference = |p: &Problem| {
        let (linear, exact) = (p.run_linear().unwrap(), p.run_nonlinear().unwrap());
        let last = linear.len() - 1;
        let rel = |a: Vector3<f64>, b: Vector3<f64>| (a - b).norm() / b.norm();
        (rel(linear.dr_m[last], exact.dr_m[last]), rel(linear.dv_m_s[last], exact.dv_m_s[last]))
    };
    let full = relative_difference(&p);
    let half = relative_difference(&common::scale_errors(&p, 0.5));
    assert!(full.0 <= 0.02 && full.1 <= 0.02, "relative differences {full:?}");
    // The neglected terms are second order: halving every error source halves the relative difference.
    for (f, h) in [(full.0, half.0), (full.1, half.1)] {
        assert!((0.45..=0.55).contains(&(h / f)), "ratio {} ({f:e} -> {h:e})", h / f);
    }
}

#[test]
fn output_decimation_does_not_change_the_values_at_shared_times() {
    let mut p = tumbling_problem(0.01, 10.0);
    let every_step = p.run_linear().unwrap();
    p.output_every = 7;
    let decimated = p.run_linear().unwrap();
    assert_eq!(decimated.len(), 1 + 1000 / 7 + 1);
    for (i, &t) in decimated.t_s.iter().enumerate() {
        let j = every_step.t_s.iter().position(|&u| u == t).expect("shared time");
        assert_eq!(decimated.row(i), every_step.row(j));
    }
}
