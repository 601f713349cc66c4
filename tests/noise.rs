//! Sensor noise (docs/METHOD.md section 8): the covariance against closed forms, with the scenario
//! keys in datasheet units parsed from TOML (so the unit conversions are tested too); its order of
//! convergence; the variance budget; the Monte Carlo against the covariance; bad input.
use sins::analysis::{
    statistics, total_covariance, total_covariance_of, MonteCarloPlan, NoiseCovariance, TotalCovariance, VarianceBudget,
};
use sins::model::NoiseModel;
use sins::run::Sensitivity;
use sins::{Scenario, SinsError};
use std::f64::consts::PI;

const DEG_RT_H: f64 = PI / 180.0 / 60.0; // rad/sqrt(s) per deg/sqrt(h)
const DEG_H: f64 = PI / 180.0 / 3600.0; // rad/s per deg/h
const UG: f64 = 9.806_65e-6; // m/s^2 per ug

/// A still or constant-thrust flight, gravity off, `A = I`, with `noise` lines in `[uncertainty]`.
fn scenario(duration_s: f64, step_s: f64, accel_x: f64, noise: &str) -> Scenario {
    let text = format!(
        "duration_s = {duration_s:?}\nstep_s = {step_s:?}\noutput_every = 10\n[gravity]\nmu_m3_s2 = 0.0\n\
         [flight]\n[[flight.segment]]\nduration_s = {duration_s:?}\naccel_m_s2 = [{accel_x:?}, 0.0, 0.0]\n\
         [uncertainty]\ndistribution = \"normal\"\n{noise}"
    );
    Scenario::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The total covariance of a scenario (constants and noise) at its output rows.
fn total(s: &Scenario) -> TotalCovariance {
    let problem = s.to_problem().unwrap();
    let uncertainty = s.uncertainty_si().unwrap().unwrap();
    let mean = uncertainty.mean_for(&problem).unwrap();
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    let noise = NoiseCovariance::compute(&problem, &s.noise_si().unwrap()).unwrap();
    total_covariance(&sensitivity, &mean, &uncertainty, &noise).unwrap()
}

/// Largest relative error of component `c`'s sigma against `expected(t)` over the rows with t > 0.
fn worst(cov: &TotalCovariance, c: usize, expected: impl Fn(f64) -> f64) -> f64 {
    let mut worst = 0.0_f64;
    for (row, &t) in cov.covariance.t_s.iter().enumerate().skip(1) {
        let e = expected(t);
        worst = worst.max((cov.covariance.sigma[row][c] - e).abs() / e);
    }
    worst
}

fn check(what: &str, error: f64) {
    println!("{what}: largest relative error {error:.3e}");
    assert!(error < 1e-6, "{what}: {error:e}");
}

// Components: dx dy dz dvx dvy dvz dpsi dtheta dgamma phi_x phi_y phi_z.
#[test]
fn gyro_white_noise_gives_phi_growing_as_the_square_root_of_time() {
    let n = [0.1, 0.2, 0.3];
    let cov = total(&scenario(100.0, 0.1, 0.0, "[uncertainty.gyro]\nangle_random_walk_deg_rt_h = [0.1, 0.2, 0.3]\n"));
    for (axis, n) in n.iter().enumerate() {
        check(&format!("gyro white noise phi[{axis}]"), worst(&cov, 9 + axis, |t| n * DEG_RT_H * t.sqrt()));
    }
    // At A = I the angle errors (9) are the rotation's components: gamma about X, psi about Y,
    // theta about Z.
    check("dgamma", worst(&cov, 8, |t| n[0] * DEG_RT_H * t.sqrt()));
    check("dpsi", worst(&cov, 6, |t| n[1] * DEG_RT_H * t.sqrt()));
    check("dtheta", worst(&cov, 7, |t| n[2] * DEG_RT_H * t.sqrt()));
}

#[test]
fn accelerometer_white_noise_gives_the_random_walk_of_velocity_and_its_integral() {
    for (key, unit) in [("velocity_random_walk_m_s_rt_h", 1.0 / 60.0), ("velocity_random_walk_ug_rt_hz", UG)] {
        let n = [0.05, 0.02, 0.01].map(|v| v * unit);
        let cov =
            total(&scenario(100.0, 0.1, 0.0, &format!("[uncertainty.accelerometer]\n{key} = [0.05, 0.02, 0.01]\n")));
        for (axis, n) in n.iter().enumerate() {
            check(&format!("{key} dV[{axis}]"), worst(&cov, 3 + axis, |t| n * t.sqrt()));
            check(&format!("{key} dR[{axis}]"), worst(&cov, axis, |t| n * (t.powi(3) / 3.0).sqrt()));
        }
    }
}

#[test]
fn rate_random_walk_gives_phi_as_t_to_the_three_halves() {
    let k = [0.5, 1.0, 2.0].map(|v| v * DEG_H / 60.0);
    let cov = total(&scenario(100.0, 0.1, 0.0, "[uncertainty.gyro]\nrate_random_walk_deg_h_rt_h = [0.5, 1.0, 2.0]\n"));
    for (axis, k) in k.iter().enumerate() {
        check(&format!("rate random walk phi[{axis}]"), worst(&cov, 9 + axis, |t| k * (t.powi(3) / 3.0).sqrt()));
    }
    // The accelerometer's acceleration random walk likewise on dV.
    let k = [1e-3, 2e-3, 3e-3].map(|v| v / 60.0);
    let cov = total(&scenario(
        100.0,
        0.1,
        0.0,
        "[uncertainty.accelerometer]\nacceleration_random_walk_m_s2_rt_h = [1e-3, 2e-3, 3e-3]\n",
    ));
    for (axis, k) in k.iter().enumerate() {
        check(&format!("acceleration random walk dV[{axis}]"), worst(&cov, 3 + axis, |t| k * (t.powi(3) / 3.0).sqrt()));
    }
}

#[test]
fn gyro_white_noise_under_thrust_tilts_the_specific_force() {
    // dV' = -skew(A W) phi with W = w e_x: dV_y = w int phi_z, dV_z = -w int phi_y.
    let w = 30.0;
    let n = [0.1, 0.2, 0.3].map(|v| v * DEG_RT_H);
    let cov = total(&scenario(60.0, 0.05, w, "[uncertainty.gyro]\nangle_random_walk_deg_rt_h = [0.1, 0.2, 0.3]\n"));
    check("dV across W (y)", worst(&cov, 4, |t| w * n[2] * (t.powi(3) / 3.0).sqrt()));
    check("dV across W (z)", worst(&cov, 5, |t| w * n[1] * (t.powi(3) / 3.0).sqrt()));
    let last = cov.covariance.sigma.len() - 1;
    assert_eq!(cov.covariance.sigma[last][3], 0.0, "no error along W");
}

#[test]
fn a_gauss_markov_bias_integrates_to_its_closed_form() {
    let (s, t_corr) = ([1.0, 2.0, 0.5].map(|v| v * DEG_H), [100.0, 20.0, 5.0]);
    let cov = total(&scenario(
        200.0,
        0.05,
        0.0,
        "[uncertainty.gyro]\nbias_instability_deg_h = [1.0, 2.0, 0.5]\nbias_correlation_s = [100.0, 20.0, 5.0]\n",
    ));
    let closed = |s: f64, tc: f64, t: f64| (2.0 * s * s * tc * tc * (t / tc - 1.0 + (-t / tc).exp())).sqrt();
    for axis in 0..3 {
        check(&format!("Gauss-Markov gyro phi[{axis}]"), worst(&cov, 9 + axis, |t| closed(s[axis], t_corr[axis], t)));
    }
    // The accelerometer's, in ug, on dV.
    let s = [100.0, 50.0, 10.0].map(|v| v * UG);
    let cov = total(&scenario(
        200.0,
        0.05,
        0.0,
        "[uncertainty.accelerometer]\nbias_instability_ug = [100.0, 50.0, 10.0]\nbias_correlation_s = [300.0, 30.0, 3.0]\n",
    ));
    for (axis, tc) in [300.0, 30.0, 3.0].into_iter().enumerate() {
        check(&format!("Gauss-Markov accelerometer dV[{axis}]"), worst(&cov, 3 + axis, |t| closed(s[axis], tc, t)));
    }
}

fn noise_error(extra_gyro: &str, extra_accel: &str) -> SinsError {
    let text = format!(
        "duration_s = 1.0\nstep_s = 0.1\n[flight]\n[[flight.segment]]\nduration_s = 1.0\n[uncertainty]\n\
         distribution = \"normal\"\n[uncertainty.gyro]\n{extra_gyro}[uncertainty.accelerometer]\n{extra_accel}"
    );
    match Scenario::from_toml_str(&text) {
        Err(e) => e,
        Ok(s) => s.noise_si().expect_err(&text),
    }
}

fn field_of(e: &SinsError) -> String {
    match e {
        SinsError::NonFinite { field, .. } | SinsError::OutOfRange { field, .. } | SinsError::Invalid { field, .. } => {
            field.clone()
        }
        SinsError::Parse { message } => message.clone(),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn every_bad_noise_key_is_an_error_naming_it() {
    let gyro_keys = [
        "angle_random_walk_deg_rt_h",
        "angle_random_walk_deg_h_rt_hz",
        "angle_random_walk_deg_s_rt_hz",
        "bias_instability_deg_h",
        "rate_random_walk_deg_h_rt_h",
    ];
    let accel_keys = [
        "velocity_random_walk_m_s_rt_h",
        "velocity_random_walk_ug_rt_hz",
        "bias_instability_m_s2",
        "bias_instability_ug",
        "acceleration_random_walk_m_s2_rt_h",
    ];
    for (section, keys) in [("gyro", &gyro_keys[..]), ("accelerometer", &accel_keys[..])] {
        for key in keys {
            for (bad, what) in [("-1.0", "negative"), ("nan", "not finite"), ("inf", "not finite")] {
                let line = format!("{key} = [0.0, 0.0, {bad}]\nbias_correlation_s = [1.0, 1.0, 1.0]\n");
                let e = if section == "gyro" { noise_error(&line, "") } else { noise_error("", &line) };
                assert_eq!(field_of(&e), format!("uncertainty.{section}.{key}[2]"), "{what}: {e}");
            }
        }
        // The correlation time: <= 0 or not finite, and missing where a bias instability is set.
        let sigma_key = if section == "gyro" { "bias_instability_deg_h" } else { "bias_instability_m_s2" };
        for bad in ["0.0", "-5.0", "nan"] {
            let line = format!("{sigma_key} = [1.0, 1.0, 1.0]\nbias_correlation_s = [10.0, 10.0, {bad}]\n");
            let e = if section == "gyro" { noise_error(&line, "") } else { noise_error("", &line) };
            assert_eq!(field_of(&e), format!("uncertainty.{section}.bias_correlation_s[2]"), "{bad}: {e}");
        }
        let line = format!("{sigma_key} = [0.0, 1.0, 0.0]\n");
        let e = if section == "gyro" { noise_error(&line, "") } else { noise_error("", &line) };
        assert_eq!(field_of(&e), format!("uncertainty.{section}.bias_correlation_s"), "{e}");
        assert!(e.to_string().contains(&format!("{sigma_key}[1]")), "{e}");
        // An unknown key names itself.
        let e = if section == "gyro" {
            noise_error("angle_random_walk = [1.0, 1.0, 1.0]\n", "")
        } else {
            noise_error("", "velocity_random_walk = [1.0, 1.0, 1.0]\n")
        };
        assert!(matches!(e, SinsError::Parse { .. }), "{e}");
        let key = if section == "gyro" { "angle_random_walk" } else { "velocity_random_walk" };
        assert!(e.to_string().contains(key), "{e}");
    }
    // Two spellings of one key.
    for (section, a, b) in [
        ("accelerometer", "velocity_random_walk_m_s_rt_h", "velocity_random_walk_ug_rt_hz"),
        ("accelerometer", "bias_instability_m_s2", "bias_instability_ug"),
        ("gyro", "angle_random_walk_deg_rt_h", "angle_random_walk_deg_h_rt_hz"),
        ("gyro", "angle_random_walk_deg_rt_h", "angle_random_walk_deg_s_rt_hz"),
        ("gyro", "angle_random_walk_deg_h_rt_hz", "angle_random_walk_deg_s_rt_hz"),
    ] {
        let line = format!("{a} = [1.0, 1.0, 1.0]\n{b} = [1.0, 1.0, 1.0]\nbias_correlation_s = [1.0, 1.0, 1.0]\n");
        let e = if section == "gyro" { noise_error(&line, "") } else { noise_error("", &line) };
        assert_eq!(field_of(&e), format!("uncertainty.{section}.{a}"), "{e}");
        assert!(e.to_string().contains(b), "{e}");
    }
    // A correlation time without a bias instability is harmless; zero keys give no noise.
    let s = scenario(1.0, 0.1, 0.0, "[uncertainty.gyro]\nbias_correlation_s = [1.0, 1.0, 1.0]\n");
    assert!(s.noise_si().unwrap().is_zero());
    // A model built in code is checked too.
    let mut m = NoiseModel::default();
    m.gyro.bias_sigma[1] = 1e-6;
    assert!(
        matches!(m.validate(), Err(SinsError::OutOfRange { ref field, .. }) if field == "noise.gyro.correlation_s[1]")
    );
}

#[test]
fn a_correlation_time_may_be_zero_where_its_bias_instability_is_zero() {
    // The block `sins allan` prints for an axis whose bias the record cannot see: sigma 0, T 0.
    for (section, sigma_key) in [("gyro", "bias_instability_deg_h"), ("accelerometer", "bias_instability_m_s2")] {
        let text = format!(
            "[uncertainty.{section}]\n{sigma_key} = [0.0, 0.001, 0.0]\nbias_correlation_s = [0.0, 50.0, 0.0]\n"
        );
        let m = scenario(1.0, 0.1, 0.0, &text).noise_si().unwrap_or_else(|e| panic!("{section}: {e}"));
        let triad = if section == "gyro" { m.gyro } else { m.accelerometer };
        assert_eq!(triad.correlation_s, [0.0, 50.0, 0.0]);
        assert!(m.validate().is_ok());
        // All zero: no noise at all, and no error.
        let zero =
            format!("[uncertainty.{section}]\n{sigma_key} = [0.0, 0.0, 0.0]\nbias_correlation_s = [0.0, 0.0, 0.0]\n");
        assert!(scenario(1.0, 0.1, 0.0, &zero).noise_si().unwrap().is_zero());
        // Zero where the sigma is not, or negative anywhere, is refused naming the axis.
        for (sigmas, times) in [("[0.0, 0.001, 0.0]", "[0.0, 0.0, 0.0]"), ("[0.0, 0.0, 0.0]", "[0.0, 0.0, -1.0]")] {
            let line = format!("{sigma_key} = {sigmas}\nbias_correlation_s = {times}\n");
            let e = if section == "gyro" { noise_error(&line, "") } else { noise_error("", &line) };
            let axis = if times.contains('-') { 2 } else { 1 };
            assert_eq!(field_of(&e), format!("uncertainty.{section}.bias_correlation_s[{axis}]"), "{e}");
        }
    }
}

#[test]
fn angle_random_walk_as_a_rate_noise_density_in_either_datasheet_unit() {
    // 1 deg/h/sqrt(Hz) is 1/60 deg/sqrt(h), 1 deg/s/sqrt(Hz) is 60 deg/sqrt(h) (two-sided
    // densities): the same sigma_phi = N sqrt(t) as the deg/sqrt(h) key.
    for (key, values, deg_rt_h) in [
        ("angle_random_walk_deg_h_rt_hz", "[6.0, 12.0, 18.0]", [0.1, 0.2, 0.3]),
        ("angle_random_walk_deg_s_rt_hz", "[0.005, 0.01, 0.02]", [0.3, 0.6, 1.2]),
    ] {
        let cov = total(&scenario(100.0, 0.1, 0.0, &format!("[uncertainty.gyro]\n{key} = {values}\n")));
        for (axis, n) in deg_rt_h.iter().enumerate() {
            check(&format!("{key} phi[{axis}]"), worst(&cov, 9 + axis, |t| n * DEG_RT_H * t.sqrt()));
        }
    }
}

#[test]
fn noise_keys_round_trip_through_toml() {
    let s = scenario(
        1.0,
        0.1,
        0.0,
        "[uncertainty.gyro]\nangle_random_walk_deg_rt_h = [0.1, 0.1, 0.1]\nbias_instability_deg_h = [1.0, 1.0, 1.0]\n\
         bias_correlation_s = [100.0, 100.0, 100.0]\nrate_random_walk_deg_h_rt_h = [0.5, 0.5, 0.5]\n\
         [uncertainty.accelerometer]\nvelocity_random_walk_ug_rt_hz = [50.0, 50.0, 50.0]\n",
    );
    let back = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, s);
    let m = s.noise_si().unwrap();
    assert!((m.gyro.white[0] - 0.1 * DEG_RT_H).abs() < 1e-18);
    assert!((m.accelerometer.white[2] - 50.0 * UG).abs() < 1e-18);
}

/// A tactical-grade IMU (datasheet units), beside the article's table of constants as 1-sigma.
const TACTICAL: &str = "[uncertainty.gyro]\nangle_random_walk_deg_rt_h = [0.15, 0.15, 0.15]\n\
    bias_instability_deg_h = [1.0, 1.0, 1.0]\nbias_correlation_s = [100.0, 100.0, 100.0]\n\
    rate_random_walk_deg_h_rt_h = [2.0, 2.0, 2.0]\n[uncertainty.accelerometer]\n\
    velocity_random_walk_ug_rt_hz = [50.0, 50.0, 50.0]\nbias_instability_ug = [100.0, 100.0, 100.0]\n\
    bias_correlation_s = [300.0, 300.0, 300.0]\nacceleration_random_walk_m_s2_rt_h = [3e-3, 3e-3, 3e-3]\n";

const ARTICLE_CONSTANTS: &str = "bias_m_s2 = [0.01, 0.01, 0.01]\nscale = [0.01, 0.01, 0.01]\n\
    nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n";

/// The article's example with `[uncertainty]` replaced by `text` after `distribution`.
fn article_with(text: &str) -> Scenario {
    let mut s = sins::article::article_example();
    let u: sins::io::UncertaintySpec = toml::from_str(&format!("distribution = \"normal\"\n{text}")).unwrap();
    s.uncertainty = Some(u);
    s
}

/// The tactical noise, with the article's constants as 1-sigma when `constants`.
fn tactical_text(constants: bool) -> String {
    if constants {
        TACTICAL
            .replace(
                "[uncertainty.gyro]\n",
                &format!("[gyro]\n{}", ARTICLE_CONSTANTS.replace("bias_m_s2", "bias_deg_h")),
            )
            .replace("[uncertainty.accelerometer]\n", &format!("[accelerometer]\n{ARTICLE_CONSTANTS}"))
    } else {
        TACTICAL.replace("[uncertainty.", "[")
    }
}

#[test]
fn the_variance_budget_sums_to_the_total() {
    let s = article_with(&tactical_text(true));
    let problem = s.to_problem().unwrap();
    let uncertainty = s.uncertainty_si().unwrap().unwrap();
    let noise = s.noise_si().unwrap();
    let inputs = sins::analysis::Inputs::new(problem.clone()).with_uncertainty(uncertainty).with_noise(noise);
    let budget = sins::analysis::VarianceBudget::compute(&inputs, None).unwrap();
    assert_eq!(budget.sources.len(), 51);
    assert_eq!(budget.sources[33], "gyro.angle_random_walk.x");
    assert_eq!(budget.sources[50], "accelerometer.acceleration_random_walk.z");
    // The total as the statistics give it, at the last row.
    let mean = uncertainty.mean_for(&problem).unwrap();
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    let covariance = NoiseCovariance::compute(&problem, &noise).unwrap();
    let stats = total_covariance(&sensitivity, &mean, &uncertainty, &covariance).unwrap();
    let last = stats.covariance.sigma.len() - 1;
    let mut worst = (0.0_f64, 0.0_f64);
    for c in 0..12 {
        let sum: f64 = budget.variance.iter().map(|v| v[c]).sum();
        let total = budget.total[c];
        let noise_sum: f64 = budget.variance[33..].iter().map(|v| v[c]).sum();
        assert!(noise_sum > 0.0 && noise_sum < total, "{c}: the noise is part of the total");
        worst.0 = worst.0.max((sum - total).abs() / total);
        worst.1 = worst.1.max((total - stats.covariance.sigma[last][c].powi(2)).abs() / total);
    }
    println!("budget: sum of the sources vs total {:.3e}, total vs the covariance {:.3e}", worst.0, worst.1);
    assert!(worst.0 < 1e-12 && worst.1 < 1e-12, "{worst:?}");
    // The CSV: a header, one row per source, the total.
    let mut csv = Vec::new();
    budget.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "source,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma,phi_x,phi_y,phi_z");
    assert_eq!(lines.len(), 53);
    assert!(lines[52].starts_with("total,") && lines[34].starts_with("gyro.angle_random_walk.x,"));
    let dir = std::env::temp_dir().join(format!("sins-noise-budget-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    budget.to_csv_file(dir.join("variance_budget.csv")).unwrap();
    assert_eq!(std::fs::read_to_string(dir.join("variance_budget.csv")).unwrap(), text);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_noise_covariance_converges_at_fourth_order() {
    // A tumbling, thrusting flight with gravity on and every kind of source: sigma at the end at
    // h, h/2, h/4 against h/32.
    let flight = sins::Flight::from_fn(|t| sins::BodyInputs {
        accel_m_s2: nalgebra::Vector3::new(25.0 + 3.0 * (0.3 * t).sin(), 2.0 * (0.2 * t).cos(), -1.5),
        rate_rad_s: nalgebra::Vector3::new(
            0.2 * (0.5 * t).sin(),
            0.1 + 0.05 * (0.4 * t).cos(),
            -0.15 * (0.1 * t).cos(),
        ),
    });
    let s = scenario(1.0, 0.1, 0.0, &TACTICAL.replace("[100.0, 100.0, 100.0]", "[3.0, 5.0, 7.0]"));
    let noise = s.noise_si().unwrap();
    let sigma_at = |h: f64| {
        let mut p = sins::Problem::new(flight.clone(), 40.0, h);
        p.attitude = sins::InitialAttitude::Angles(nalgebra::Vector3::new(0.2, 0.6, -0.4));
        p.position_m = nalgebra::Vector3::new(0.0, 1.0e5, 0.0);
        let c = NoiseCovariance::compute(&p, &noise).unwrap();
        c.p[c.len() - 1].diagonal().map(f64::sqrt)
    };
    let reference = sigma_at(0.2 / 32.0);
    let errors: Vec<f64> =
        [0.2, 0.1, 0.05].iter().map(|&h| (sigma_at(h) - reference).component_div(&reference).amax()).collect();
    let ratios = [errors[0] / errors[1], errors[1] / errors[2]];
    println!("noise covariance: relative sigma errors {errors:?}, ratios {ratios:.2?} (order 4: 16)");
    for r in ratios {
        assert!((12.0..20.0).contains(&r), "{ratios:?} {errors:?}");
    }
}

/// The article's example with the tactical noise alone (zero-mean, no random constants): the
/// problem, its statistics inputs and the noise covariance at the output rows.
struct NoiseOnly {
    sensitivity: Sensitivity,
    nominal: sins::analysis::NominalSteps,
    mean: sins::run::ArticleParameters,
    uncertainty: sins::analysis::Uncertainty,
    noise: NoiseModel,
    covariance: NoiseCovariance,
}

fn noise_only() -> NoiseOnly {
    let mut s = article_with(&tactical_text(false));
    s.accelerometer = sins::io::AccelerometerSpec::default();
    s.gyro = sins::io::GyroSpec::default();
    let problem = s.to_problem().unwrap();
    let uncertainty = s.uncertainty_si().unwrap().unwrap();
    let noise = s.noise_si().unwrap();
    NoiseOnly {
        sensitivity: Sensitivity::compute(&problem).unwrap(),
        nominal: sins::analysis::NominalSteps::compute(&problem).unwrap(),
        mean: uncertainty.mean_for(&problem).unwrap(),
        uncertainty,
        covariance: NoiseCovariance::compute(&problem, &noise).unwrap(),
        noise,
    }
}

#[test]
fn the_noise_monte_carlo_agrees_with_the_covariance() {
    use sins::analysis::{MonteCarloOptions, OutputRows};
    let n = noise_only();
    let runs = 4000;
    let options = MonteCarloOptions { runs, seed: 2018, keep: runs, progress: None, cancel: None, products: false };
    let started = std::time::Instant::now();
    let mc = sins::analysis::noise_monte_carlo(
        &n.sensitivity,
        &n.nominal,
        &n.mean,
        &n.uncertainty,
        &n.noise,
        &OutputRows::Last,
        &options,
    )
    .unwrap();
    let elapsed = started.elapsed();
    let stats = total_covariance(&n.sensitivity, &n.mean, &n.uncertainty, &n.covariance).unwrap();
    let last = stats.covariance.sigma.len() - 1;
    let bound = 3.0 / (2.0 * runs as f64).sqrt();
    let mut ratios = Vec::new();
    for c in 0..12 {
        let ratio = mc.sigma[0][c] / stats.covariance.sigma[last][c];
        ratios.push(format!("{} {ratio:.4}", sins::run::COMPONENTS[c]));
        assert!((ratio - 1.0).abs() < bound, "{}: {ratio} outside 1 +- {bound}", sins::run::COMPONENTS[c]);
    }
    // The mean normalised error squared of (phi, dV, dR) is 9, within 3 of its standard errors.
    let p_inv = n.covariance.p[last].try_inverse().unwrap();
    let mut nees = 0.0;
    for sample in &mc.samples {
        let c = &sample[0];
        let x =
            nalgebra::SVector::<f64, 9>::from_column_slice(&[c[9], c[10], c[11], c[3], c[4], c[5], c[0], c[1], c[2]]);
        nees += (x.transpose() * p_inv * x)[0];
    }
    nees /= runs as f64;
    let nees_bound = 3.0 * (2.0 * 9.0 / runs as f64).sqrt();
    println!(
        "noise Monte Carlo, {runs} samples in {elapsed:?}: sigma ratios (bound 1 +- {bound:.4}) {}; mean NEES {nees:.4} (9 +- {nees_bound:.4})",
        ratios.join(", ")
    );
    assert!((nees - 9.0).abs() < nees_bound, "NEES {nees}");
}

#[test]
fn the_noise_monte_carlo_is_bit_identical_whatever_the_threads() {
    use sins::analysis::{MonteCarloOptions, OutputRows};
    let n = noise_only();
    let options = MonteCarloOptions { runs: 300, seed: 7, keep: 3, progress: None, cancel: None, products: false };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            sins::analysis::noise_monte_carlo(
                &n.sensitivity,
                &n.nominal,
                &n.mean,
                &n.uncertainty,
                &n.noise,
                &OutputRows::Indices(vec![10, n.sensitivity.last()]),
                &options,
            )
            .unwrap()
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
    assert_eq!(one.samples.len(), 3);
}

#[test]
fn the_weighted_and_the_stepped_monte_carlo_see_the_same_samples() {
    // One row takes the weighted sum, two the samples stepped forward: the same draws.
    use sins::analysis::{MonteCarloOptions, OutputRows};
    let n = noise_only();
    let options = MonteCarloOptions { runs: 200, seed: 3, keep: 200, progress: None, cancel: None, products: false };
    let mc = |rows: OutputRows| {
        sins::analysis::noise_monte_carlo(
            &n.sensitivity,
            &n.nominal,
            &n.mean,
            &n.uncertainty,
            &n.noise,
            &rows,
            &options,
        )
        .unwrap()
    };
    let last = n.sensitivity.last();
    let (weighted, stepped) = (mc(OutputRows::Last), mc(OutputRows::Indices(vec![last / 2, last])));
    let mut worst = 0.0_f64;
    for (a, b) in weighted.samples.iter().zip(&stepped.samples) {
        for c in [0, 1, 2, 3, 4, 5, 7, 9, 10, 11] {
            worst = worst.max((a[0][c] - b[1][c]).abs() / stepped.sigma[1][c]);
        }
    }
    println!("weighted vs stepped samples: largest difference {worst:.3e} sigma");
    assert!(worst < 1e-9, "{worst:e}");
}

/// A turning, thrusting flight of two segments (a boundary inside a step), gravity on.
fn turning(noise_or_constants: &str) -> Scenario {
    turning_at(0.1, noise_or_constants)
}

/// [`turning`] at step `step_s`, output every 0.5 s.
fn turning_at(step_s: f64, noise_or_constants: &str) -> Scenario {
    let output_every = (0.5 / step_s).round();
    let text = format!(
        "duration_s = 40.0\nstep_s = {step_s:?}\noutput_every = {output_every}\n[initial]\nattitude_deg = [10.0, 60.0, -20.0]\n\
         [flight]\n[[flight.segment]]\nduration_s = 20.05\naccel_m_s2 = [20.0, 1.0, -2.0]\nrate_deg_s = [3.0, -2.0, 5.0]\n\
         [[flight.segment]]\nduration_s = 19.95\naccel_m_s2 = [5.0, -3.0, 4.0]\nrate_deg_s = [-4.0, 6.0, 1.0]\n\
         [uncertainty]\ndistribution = \"normal\"\n{noise_or_constants}"
    );
    Scenario::from_toml_str(&text).unwrap()
}

#[test]
fn a_gauss_markov_bias_of_endless_correlation_is_a_random_constant() {
    // The phi form of (8) driven by a bias that never decorrelates must give the covariance of the
    // random constant bias through the sensitivities of (8) itself (drift over the flight:
    // t / T = 4e-11). RK4 on the Lyapunov equation is exact only for variances of degree <= 4 in
    // t, and a constant gyro bias gives dR ~ t^3, a variance ~ t^6: its relative error at the n-th
    // step is of order n^-4 (8e-3 after 5 steps), the integrator's truncation, so the comparison
    // starts at 10 s (100 steps).
    for (triad, sigma_key, constant_key) in
        [("gyro", "bias_instability_deg_h", "bias_deg_h"), ("accelerometer", "bias_instability_m_s2", "bias_m_s2")]
    {
        let values = if triad == "gyro" { "[1.0, 2.0, 3.0]" } else { "[0.01, 0.02, 0.03]" };
        let difference = |step_s: f64| {
            let noise = total(&turning_at(
                step_s,
                &format!("[uncertainty.{triad}]\n{sigma_key} = {values}\nbias_correlation_s = [1e12, 1e12, 1e12]\n"),
            ));
            let constants = total(&turning_at(step_s, &format!("[uncertainty.{triad}]\n{constant_key} = {values}\n")));
            let mut worst = 0.0_f64;
            let rows = noise.noise_variance.iter().zip(&constants.constants_variance).zip(&noise.covariance.t_s);
            for ((n, c), _) in rows.filter(|(_, t)| **t >= 10.0) {
                for k in 0..12 {
                    worst = worst.max((n[k] - c[k]).abs() / c[k]);
                }
            }
            worst
        };
        let (coarse, fine) = (difference(0.1), difference(0.05));
        let worst = coarse;
        println!("{triad}: Gauss-Markov of T = 1e12 s vs the random constant from 10 s on, largest relative variance difference {worst:.3e}");
        println!("  at h = 0.05 s: {fine:.3e} ({:.1} x smaller)", coarse / fine);
        assert!(worst < 1e-4, "{triad}: {worst:e}");
        assert!(fine < 1e-9 || (12.0..20.0).contains(&(coarse / fine)), "{triad}: {coarse:e} then {fine:e}");
    }
}

#[test]
fn sigma_at_every_step_contains_the_output_rows() {
    let s = turning(&format!("{TACTICAL}[uncertainty.initial_errors]\nposition_m = [1.0, 2.0, 3.0]\n"));
    let problem = s.to_problem().unwrap();
    let uncertainty = s.uncertainty_si().unwrap().unwrap();
    let noise = s.noise_si().unwrap();
    let dense = sins::analysis::total_covariance_every_step(&problem, &uncertainty, &noise).unwrap();
    let rows = total(&s);
    assert_eq!(dense.covariance.t_s.len(), 401);
    assert_eq!(rows.covariance.t_s.len(), 81);
    for (i, t) in rows.covariance.t_s.iter().enumerate() {
        let j = dense.covariance.t_s.iter().position(|x| (x - t).abs() < 1e-9).unwrap();
        for k in 0..12 {
            let (a, b) = (rows.covariance.sigma[i][k], dense.covariance.sigma[j][k]);
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-300), "t = {t} component {k}: {a} vs {b}");
        }
    }
}

#[test]
fn the_monte_carlo_of_constants_and_noise_agrees_with_the_total_covariance() {
    use sins::analysis::{MonteCarloOptions, OutputRows};
    let mut s = article_with(&tactical_text(true));
    s.step_s = 0.1;
    s.accelerometer = sins::io::AccelerometerSpec::default();
    s.gyro = sins::io::GyroSpec::default();
    let problem = s.to_problem().unwrap();
    let uncertainty = s.uncertainty_si().unwrap().unwrap();
    let noise = s.noise_si().unwrap();
    let mean = uncertainty.mean_for(&problem).unwrap();
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    let nominal = sins::analysis::NominalSteps::compute(&problem).unwrap();
    let stats =
        total_covariance(&sensitivity, &mean, &uncertainty, &NoiseCovariance::compute(&problem, &noise).unwrap())
            .unwrap();
    let runs = 4000;
    let rows = vec![sensitivity.len() / 2, sensitivity.last()];
    let mc = sins::analysis::noise_monte_carlo(
        &sensitivity,
        &nominal,
        &mean,
        &uncertainty,
        &noise,
        &OutputRows::Indices(rows.clone()),
        &MonteCarloOptions::new(runs, 9),
    )
    .unwrap();
    // 3 standard errors, plus 2e-3 for what the covariance linearises (the (1 + k) phi products
    // and the angles (9)), as for the constants alone.
    let bound = 3.0 / (2.0 * runs as f64).sqrt() + 2e-3;
    let mut worst = 0.0_f64;
    for (i, &row) in rows.iter().enumerate() {
        for c in [0, 1, 2, 3, 4, 5, 7, 9, 10, 11] {
            let ratio = mc.sigma[i][c] / stats.covariance.sigma[row][c];
            worst = worst.max((ratio - 1.0).abs());
            assert!((ratio - 1.0).abs() < bound, "t = {} {c}: {ratio}", mc.t_s[i]);
        }
    }
    println!("constants and noise: largest |sigma ratio - 1| {worst:.4} (bound {bound:.4})");
}

#[test]
fn the_statistics_include_the_noise_and_no_longer_warn_that_they_leave_it_out() {
    let s = turning(TACTICAL);
    let stats = s.inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(0, 0, 0))).unwrap();
    assert!(stats.warnings.iter().all(|w| !w.contains("sensor noise")), "{:?}", stats.warnings);
    assert_eq!(stats.covariance, total(&s).covariance);
    // A bad noise key fails the statistics too, naming it.
    let bad = turning("[uncertainty.gyro]\nbias_instability_deg_h = [1.0, 1.0, 1.0]\n");
    match bad.inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(0, 0, 0))) {
        Err(SinsError::Invalid { field, .. }) => assert_eq!(field, "uncertainty.gyro.bias_correlation_s"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_scenario_entry_points_give_the_same_numbers() {
    let s = turning(TACTICAL);
    assert_eq!(s.inputs().and_then(|i| total_covariance_of(&i, false)).unwrap(), total(&s));
    let dense = s.inputs().and_then(|i| total_covariance_of(&i, true)).unwrap();
    assert_eq!(dense.covariance.t_s.len(), 401);
    let budget = s.inputs().and_then(|i| VarianceBudget::compute(&i, Some(20.0))).unwrap();
    assert!((budget.t_s - 20.0).abs() < 1e-9, "{}", budget.t_s);
    let row = dense.covariance.t_s.iter().position(|t| *t == budget.t_s).unwrap();
    for c in 0..12 {
        let v = dense.covariance.sigma[row][c].powi(2);
        assert!((budget.total[c] - v).abs() <= 1e-12 * v, "{c}");
    }
    let mut bare = s.clone();
    bare.uncertainty = None;
    assert!(matches!(
        bare.inputs().and_then(|i| total_covariance_of(&i, false)),
        Err(SinsError::Invalid { ref field, .. }) if field == "uncertainty"
    ));
    assert!(bare.inputs().and_then(|i| VarianceBudget::compute(&i, None)).is_err());
    assert!(matches!(
        s.inputs().and_then(|i| VarianceBudget::compute(&i, Some(99.0))),
        Err(SinsError::OutOfRange { ref field, .. }) if field == "at_s"
    ));
}

/// `var(int_0^t b)` of a stationary Gauss-Markov bias `(s, T)`: `2 s^2 T^2 (u - 1 + e^(-u))`,
/// `u = t/T`, written without cancellation for small u.
fn gauss_markov_integral_variance(s: f64, tc: f64, t: f64) -> f64 {
    let u = t / tc;
    2.0 * s * s * tc * tc * ((-u).exp_m1() + u)
}

/// `var(int_0^t (t - u) b(u) du)` (the double integral), `s^2 T^4 (2u^3 - 3u^2 + 6 - 6 e^(-u) (1 + u)) / 3`.
fn gauss_markov_double_integral_variance(s: f64, tc: f64, t: f64) -> f64 {
    let u = t / tc;
    s * s * tc.powi(4) * (2.0 * u.powi(3) - 3.0 * u * u + 6.0 - 6.0 * (-u).exp() * (1.0 + u)) / 3.0
}

/// Step over correlation time, from a bias that is nearly constant over a step to one that is
/// nearly white within it (the values near 2.8 are where RK4 on the bias state diverges).
const STEP_OVER_CORRELATION: [f64; 11] = [0.01, 0.1, 0.5, 1.0, 2.0, 2.78, 2.86, 3.3, 5.0, 10.0, 100.0];

#[test]
fn a_gauss_markov_bias_is_exact_for_any_correlation_time_against_the_step() {
    // Gravity off, at rest, A = I, 10 s at 0.01 s: phi is the integral of the gyro bias, dV that
    // of the accelerometer's and dR its double integral, whatever T is against the step.
    let (h, s_gyro, s_accel) = (0.01, 100.0 * DEG_H, 1e-3);
    let mut worst = [0.0_f64; 2];
    for ratio in STEP_OVER_CORRELATION {
        let tc = h / ratio;
        let text = format!(
            "[uncertainty.gyro]\nbias_instability_deg_h = [100.0, 0.0, 0.0]\nbias_correlation_s = [{tc:?}, 0.0, 0.0]\n\
             [uncertainty.accelerometer]\nbias_instability_m_s2 = [0.0, 1e-3, 0.0]\nbias_correlation_s = [0.0, {tc:?}, 0.0]\n"
        );
        let cov = total(&scenario(10.0, h, 0.0, &text));
        for (row, &t) in cov.covariance.t_s.iter().enumerate().skip(1) {
            let sigma = &cov.covariance.sigma[row];
            let expected = [
                (9, gauss_markov_integral_variance(s_gyro, tc, t)),
                (4, gauss_markov_integral_variance(s_accel, tc, t)),
                (1, gauss_markov_double_integral_variance(s_accel, tc, t)),
            ];
            for (c, variance) in expected {
                // dR's closed form cancels below t/T ~ 0.5.
                if c == 1 && t / tc < 0.5 {
                    continue;
                }
                // phi and dV are the bias's integral over the steps, exact by construction. dR's
                // variance takes RK4's truncation of the in-step covariance (of degree 5 in the
                // step's time): per step a fixed fraction of that step's own share, so at most
                // 0.25 (h/t)^2 of the total (measured: 8.5e-6 at h/T = 0.01, 0.017 at 1, 0.24 at 100).
                let error = (sigma[c].powi(2) - variance).abs() / variance;
                let tolerance = if c == 1 { 0.3 * (h / t).powi(2) } else { 1e-9 };
                assert!(
                    error < tolerance,
                    "h/T {ratio}, t {t}, component {c}: {} against {variance}",
                    sigma[c].powi(2)
                );
                let scaled = if c == 1 { error * (t / h).powi(2) } else { error };
                worst[usize::from(c == 1)] = worst[usize::from(c == 1)].max(scaled);
            }
        }
    }
    println!(
        "Gauss-Markov at h/T 0.01 .. 100: largest relative variance error of phi and dV {:.3e}, of dR {:.3e} (h/t)^2",
        worst[0], worst[1]
    );
}

#[test]
fn the_gauss_markov_monte_carlo_is_unbiased_for_any_correlation_time() {
    use sins::analysis::{MonteCarloOptions, OutputRows};
    // The gyro bias on all three axes (independent): the pooled variance of phi at the end over
    // 3 x 2000 samples against the closed form, within 3/sqrt(2 n) in sigma.
    let (h, s, runs) = (0.01, 100.0 * DEG_H, 2000);
    for ratio in [1.0, 2.0, 2.78, 10.0, 100.0] {
        let tc = h / ratio;
        let text = format!(
            "[uncertainty.gyro]\nbias_instability_deg_h = [100.0, 100.0, 100.0]\nbias_correlation_s = [{tc:?}, {tc:?}, {tc:?}]\n"
        );
        let sc = scenario(10.0, h, 0.0, &text);
        let problem = sc.to_problem().unwrap();
        let uncertainty = sc.uncertainty_si().unwrap().unwrap();
        let sensitivity = Sensitivity::compute(&problem).unwrap();
        let nominal = sins::analysis::NominalSteps::compute(&problem).unwrap();
        let options = MonteCarloOptions { runs, seed: 17, keep: runs, progress: None, cancel: None, products: false };
        let mc = sins::analysis::noise_monte_carlo(
            &sensitivity,
            &nominal,
            &uncertainty.mean_for(&problem).unwrap(),
            &uncertainty,
            &sc.noise_si().unwrap(),
            &OutputRows::Last,
            &options,
        )
        .unwrap();
        let t = *sensitivity.t_s.last().unwrap();
        let pooled: f64 = mc.samples.iter().map(|x| x[0][9].powi(2) + x[0][10].powi(2) + x[0][11].powi(2)).sum::<f64>()
            / (3 * runs) as f64;
        let ratio_sigma = (pooled / gauss_markov_integral_variance(s, tc, t)).sqrt();
        let band = 3.0 / (2.0 * (3 * runs) as f64).sqrt();
        println!("h/T {ratio}: Monte Carlo sigma / closed form {ratio_sigma:.4} (band {band:.4})");
        assert!((ratio_sigma - 1.0).abs() < band, "h/T {ratio}: {ratio_sigma}");
    }
}
