//! Requirements with sensor noise (issue 9): a `3sigma` requirement's sigma includes the noise of
//! `[uncertainty.gyro]` / `[uncertainty.accelerometer]`, and the allocation covers the six noise
//! groups (`gyro.angle_random_walk` .. `accelerometer.acceleration_random_walk`). Each test holds
//! the verdict to numbers independent of `requirements.rs`: closed forms, the covariance APIs of
//! `noise_covariance`, a dense run, and the verdicts recorded before the noise (bit for bit).
use sins::analysis::TotalCovariance;
use sins::analysis::{check, total_covariance_of, AllocationStatus, Requirements, Verdict, NOISE_GROUPS};
use sins::units::DEG;
use sins::{article, Scenario};

fn scenario(toml: &str) -> Scenario {
    Scenario::from_toml_str(toml).unwrap_or_else(|e| panic!("{e}\n{toml}"))
}

/// The article's flight with `uncertainty` (TOML of an `[uncertainty]` section, or none).
fn article_with(uncertainty: Option<&str>, output_every: usize) -> Scenario {
    let mut s = article::article_example();
    s.output_every = output_every;
    s.uncertainty = uncertainty.map(|u| toml::from_str(u).unwrap_or_else(|e| panic!("{e}\n{u}")));
    s
}

const CONSTANTS: &str =
    "distribution = \"normal\"\n[gyro]\nscale = [0.001, 0.001, 0.001]\nbias_deg_h = [1.0, 2.0, 3.0]\n\
     [accelerometer]\nbias_m_s2 = [0.01, 0.01, 0.01]\n";

/// Requirements of every kind: each quantity class, `end`, `max`, a time, both bases.
const MIXED: &str = "[[requirement]]\nquantity = \"position_error_norm\"\nlimit = 500.0\n\
     [[requirement]]\nquantity = \"dy\"\nat = \"max\"\nlimit = 300.0\nbasis = \"3sigma\"\n\
     [[requirement]]\nquantity = \"dtheta\"\nat = 30.0\nlimit = 2.0\nbasis = \"3sigma\"\n\
     [[requirement]]\nquantity = \"velocity_error_norm\"\nat = \"max\"\nlimit = 50.0\nbasis = \"3sigma\"\n\
     [[requirement]]\nquantity = \"attitude_error_norm\"\nlimit = 3.0\nbasis = \"3sigma\"\n\
     [[requirement]]\nquantity = \"phi_z\"\nat = \"max\"\nlimit = 2.0\n";

const VALUE_ONLY: &str = "[[requirement]]\nquantity = \"position_error_norm\"\nlimit = 500.0\n\
     [[requirement]]\nquantity = \"dvy\"\nat = \"max\"\nlimit = 15.0\n\
     [[requirement]]\nquantity = \"dpsi\"\nat = 40.0\nlimit = 0.1\n";

/// The cases whose verdicts were recorded before the noise entered the requirements.
fn baseline_cases() -> Vec<(&'static str, Verdict)> {
    let reqs = |t: &str| Requirements::from_toml_str(t).unwrap();
    vec![
        (
            "article, constants, mixed",
            article_with(Some(CONSTANTS), 10).inputs().and_then(|i| check(&i, &reqs(MIXED))).unwrap(),
        ),
        (
            "article, no uncertainty, value",
            article_with(None, 10).inputs().and_then(|i| check(&i, &reqs(VALUE_ONLY))).unwrap(),
        ),
        (
            "article, constants, value",
            article_with(Some(CONSTANTS), 100).inputs().and_then(|i| check(&i, &reqs(VALUE_ONLY))).unwrap(),
        ),
    ]
}

const BASELINE: &str = "tests/data/requirements_baseline.json";

#[test]
fn a_scenario_without_noise_gives_the_verdict_recorded_before_the_noise_bit_for_bit() {
    let now: Vec<(String, String)> =
        baseline_cases().into_iter().map(|(n, v)| (n.to_owned(), v.to_json_string().unwrap())).collect();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(BASELINE);
    if std::env::var_os("SINS_WRITE_REQUIREMENTS_BASELINE").is_some() {
        std::fs::write(&path, serde_json::to_string_pretty(&now).unwrap()).unwrap();
        return;
    }
    let recorded: Vec<(String, String)> = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(recorded.len(), now.len());
    for ((name, before), (_, after)) in recorded.iter().zip(&now) {
        // serde_json writes the shortest text that reads back to the same f64: equal text is
        // equal bits.
        assert_eq!(before, after, "{name}");
        println!("{name}: identical to the recorded verdict ({} bytes of JSON)", after.len());
    }
}

/// A still flight (no thrust), gravity off, `A = I`, with `noise` lines in `[uncertainty]`.
fn still(duration_s: f64, noise: &str) -> Scenario {
    scenario(&format!(
        "duration_s = {duration_s:?}\nstep_s = 0.1\noutput_every = 10\n[gravity]\nmu_m3_s2 = 0.0\n\
         [flight]\n[[flight.segment]]\nduration_s = {duration_s:?}\naccel_m_s2 = [0.0, 0.0, 0.0]\n\
         [uncertainty]\ndistribution = \"normal\"\n{noise}"
    ))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Gyro white noise `N` alone on a still flight with `A = I`: `phi_i = N_i sqrt(t)` exactly, so a
/// 3-sigma requirement achieves `3 N sqrt(t)`, at the end and (it grows) as the maximum.
#[test]
fn gyro_white_noise_alone_achieves_three_n_root_t() {
    let n = [0.1, 0.2, 0.3]; // deg/sqrt(h)
    let s = still(100.0, "[uncertainty.gyro]\nangle_random_walk_deg_rt_h = [0.1, 0.2, 0.3]\n");
    // In deg: 3 N sqrt(t) with N in deg/sqrt(s) = n / 60.
    let three_n_root_t = |n: f64, t: f64| 3.0 * n / 60.0 * t.sqrt();
    let expected = [
        three_n_root_t(n[0], 100.0),
        three_n_root_t(n[2], 100.0),
        three_n_root_t(n[1], 100.0),
        three_n_root_t((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt(), 100.0),
        // At A = I theta is the rotation about Z.
        three_n_root_t(n[2], 50.0),
    ];
    // Limits at 2, 4, 5, 3, 6 times the closed form: the multiple of the one group is 2 (phi_x).
    let reqs = Requirements::from_toml_str(&format!(
        "[[requirement]]\nquantity = \"phi_x\"\nlimit = {:?}\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"phi_z\"\nat = \"max\"\nlimit = {:?}\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"phi_y\"\nat = \"max\"\nlimit = {:?}\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"attitude_error_norm\"\nlimit = {:?}\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"dtheta\"\nat = 50.0\nlimit = {:?}\nbasis = \"3sigma\"\n",
        2.0 * expected[0],
        4.0 * expected[1],
        5.0 * expected[2],
        3.0 * expected[3],
        6.0 * expected[4]
    ))
    .unwrap();
    let v = s.inputs().and_then(|i| check(&i, &reqs)).unwrap();
    for ((r, e), t) in v.results.iter().zip(expected).zip([100.0, 100.0, 100.0, 100.0, 50.0]) {
        println!(
            "{}: achieved {:.15} deg, 3 N sqrt(t) = {e:.15} deg, relative {:.2e}",
            r.name,
            r.achieved,
            rel(r.achieved, e)
        );
        assert!(rel(r.achieved, e) < 1e-12, "{}: {} vs {e}", r.name, r.achieved);
        assert!((r.t_s - t).abs() < 1e-9, "{}: t = {}", r.name, r.t_s);
    }
    // Only the noise has a size: one group, gyro.angle_random_walk, and the uniform multiple.
    let groups: Vec<&str> = v.allocation.iter().map(|a| a.group.as_str()).collect();
    assert_eq!(groups, ["gyro.angle_random_walk"]);
    for a in v.allocation.iter().chain([&v.uniform]) {
        println!("{}: multiple {:.12} (closed form 2), binding {:?}", a.group, a.multiple, a.binding_name);
        assert_eq!(a.status, AllocationStatus::Limited);
        assert!(rel(a.multiple, 2.0) < 2e-9, "{a:?}");
        assert_eq!(a.binding, Some(0));
    }
}

/// A pure-noise group's achieved 3 sigma is linear in its multiple (the variance goes as m^2), so
/// its multiple is exactly `limit / achieved` of the requirement it binds; two groups acting on
/// separate components (no thrust, no gravity: gyro noise does not reach dV) are allocated
/// separately and the uniform multiple is the smaller.
#[test]
fn a_pure_noise_groups_multiple_is_limit_over_achieved() {
    let s = still(
        60.0,
        "[uncertainty.gyro]\nbias_instability_deg_h = [0.5, 0.5, 0.5]\nbias_correlation_s = [20.0, 20.0, 20.0]\n\
         [uncertainty.accelerometer]\nvelocity_random_walk_m_s_rt_h = [0.03, 0.0, 0.0]\n",
    );
    let reqs = Requirements::from_toml_str(
        "[[requirement]]\nquantity = \"phi_y\"\nat = \"max\"\nlimit = 0.05\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"dvx\"\nlimit = 0.05\nbasis = \"3sigma\"\n",
    )
    .unwrap();
    let v = s.inputs().and_then(|i| check(&i, &reqs)).unwrap();
    let groups: Vec<&str> = v.allocation.iter().map(|a| a.group.as_str()).collect();
    assert_eq!(groups, ["gyro.bias_instability", "accelerometer.velocity_random_walk"]);
    // dvx of white noise alone: N sqrt(t), N = 0.03/60 m/s/sqrt(s).
    let dvx = 3.0 * 0.03 / 60.0 * 60.0_f64.sqrt();
    assert!(rel(v.results[1].achieved, dvx) < 1e-12, "{} vs {dvx}", v.results[1].achieved);
    let ratios = [0.05 / v.results[0].achieved, 0.05 / v.results[1].achieved];
    for (i, a) in v.allocation.iter().enumerate() {
        println!(
            "{}: multiple {:.12}, limit / achieved {:.12}, relative {:.2e}",
            a.group,
            a.multiple,
            ratios[i],
            rel(a.multiple, ratios[i])
        );
        assert_eq!((a.status, a.binding), (AllocationStatus::Limited, Some(i)));
        assert!(rel(a.multiple, ratios[i]) < 2e-9, "{a:?}");
    }
    let smaller = ratios[0].min(ratios[1]);
    println!("uniform: {:.12} vs {smaller:.12}", v.uniform.multiple);
    assert!(rel(v.uniform.multiple, smaller) < 2e-9, "{:?}", v.uniform);
}

const NOISE: &str = "angle_random_walk_deg_rt_h = [0.05, 0.05, 0.05]\nbias_instability_deg_h = [0.5, 0.5, 0.5]\n\
     bias_correlation_s = [100.0, 100.0, 100.0]\nrate_random_walk_deg_h_rt_h = [2.0, 2.0, 2.0]\n";
const ACCEL_NOISE: &str =
    "velocity_random_walk_m_s_rt_h = [0.03, 0.03, 0.03]\nbias_instability_ug = [1000.0, 1000.0, 1000.0]\n\
     bias_correlation_s = [60.0, 60.0, 60.0]\nacceleration_random_walk_m_s2_rt_h = [0.01, 0.01, 0.01]\n";

/// The article's flight with the random constants of [`CONSTANTS`] and all six noise processes.
fn constants_and_noise(output_every: usize) -> Scenario {
    let u = CONSTANTS
        .replace("[gyro]\n", &format!("[gyro]\n{NOISE}"))
        .replace("[accelerometer]\n", &format!("[accelerometer]\n{ACCEL_NOISE}"));
    article_with(Some(&u), output_every)
}

/// `|mean| + 3 sqrt(var_constants + var_noise)` of components `range` (a norm when more than
/// one) at `row`, in the unit of the requirement (`per_unit` SI per unit).
fn independent(cov: &TotalCovariance, row: usize, range: std::ops::Range<usize>, per_unit: f64) -> f64 {
    let mean = cov.covariance.mean[row][range.clone()].iter().map(|m| m * m).sum::<f64>().sqrt();
    let var: f64 = range.map(|c| cov.constants_variance[row][c] + cov.noise_variance[row][c]).sum();
    (mean + 3.0 * var.sqrt()) / per_unit
}

/// Constants and noise together: the achieved 3 sigma is `|mean| + 3 sqrt(var_constants +
/// var_noise)` from the covariance API (`scenario_total_covariance`, the noise of all sources at
/// once), at the end, at a time, as the maximum over every step; a value requirement ignores the
/// noise; a noise group's multiple solves `|mean| + 3 sqrt(vc + m^2 vn_group) = limit`.
#[test]
fn constants_and_noise_achieve_the_mean_plus_three_total_sigma() {
    let s = constants_and_noise(10);
    let reqs = Requirements::from_toml_str(
        "[[requirement]]\nquantity = \"dy\"\nlimit = 400.0\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"position_error_norm\"\nlimit = 2000.0\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"dtheta\"\nat = 30.0\nlimit = 2.0\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"velocity_error_norm\"\nat = \"max\"\nlimit = 50.0\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"attitude_error_norm\"\nat = \"max\"\nlimit = 3.0\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"position_error_norm\"\nlimit = 500.0\n",
    )
    .unwrap();
    let v = s.inputs().and_then(|i| check(&i, &reqs)).unwrap();
    let end = s.inputs().and_then(|i| total_covariance_of(&i, false)).unwrap();
    let dense = s.inputs().and_then(|i| total_covariance_of(&i, true)).unwrap();
    let last = end.covariance.t_s.len() - 1;
    let row_30 = dense.covariance.t_s.iter().position(|t| (t - 30.0).abs() < 1e-9).unwrap();
    let max = |range: std::ops::Range<usize>, per_unit: f64| {
        (0..dense.covariance.t_s.len())
            .map(|row| (independent(&dense, row, range.clone(), per_unit), dense.covariance.t_s[row]))
            .fold((f64::NEG_INFINITY, 0.0), |a, b| if b.0 > a.0 { b } else { a })
    };
    let expected = [
        (independent(&end, last, 1..2, 1.0), 66.0),
        (independent(&end, last, 0..3, 1.0), 66.0),
        (independent(&dense, row_30, 7..8, DEG), 30.0),
        max(3..6, 1.0),
        max(9..12, DEG),
    ];
    for (r, (e, t)) in v.results.iter().zip(expected) {
        println!(
            "{}: achieved {:.12}, independent {e:.12} (t {} / {t}), relative {:.2e}",
            r.name,
            r.achieved,
            r.t_s,
            rel(r.achieved, e)
        );
        assert!(rel(r.achieved, e) < 1e-9, "{}: {} vs {e}", r.name, r.achieved);
        assert!((r.t_s - t).abs() < 1e-9, "{}: {} vs {t}", r.name, r.t_s);
    }
    // The noise matters here: it is a sizeable part of the variance of dy at the end.
    let (vc, vn) = (end.constants_variance[last][1], end.noise_variance[last][1]);
    println!("dy at the end: constants variance {vc:.6e} m^2, noise variance {vn:.6e} m^2");
    assert!(vn > 0.2 * vc, "{vn} vs {vc}");
    // A value requirement: the noise has no mean, the same as without it.
    let without = article_with(Some(CONSTANTS), 10).inputs().and_then(|i| check(&i, &reqs)).unwrap();
    assert_eq!(v.results[5], without.results[5]);
    let groups: Vec<&str> = v.allocation.iter().map(|a| a.group.as_str()).collect();
    let constant_groups = [
        "accelerometer.bias",
        "accelerometer.scale",
        "accelerometer.nonorthogonality",
        "gyro.bias",
        "gyro.scale",
        "gyro.nonorthogonality",
    ];
    assert_eq!(groups, constant_groups.iter().chain(&NOISE_GROUPS).copied().collect::<Vec<_>>());
}

/// With constants and one noise group, the group's multiple `m` solves, for the one requirement,
/// `|mean| + 3 sqrt(vc + m^2 vn) = limit`: `m = sqrt(((limit - |mean|) / 3)^2 - vc) / sqrt(vn)`,
/// `vc` and `vn` from the covariance API.
#[test]
fn a_noise_groups_multiple_with_constants_solves_the_closed_form() {
    let u = CONSTANTS.replace(
        "[accelerometer]\n",
        "[accelerometer]\nbias_instability_ug = [1000.0, 1000.0, 1000.0]\nbias_correlation_s = [60.0, 60.0, 60.0]\n",
    );
    let s = article_with(Some(&u), 10);
    let limit = 250.0;
    let reqs = Requirements::from_toml_str(&format!(
        "[[requirement]]\nquantity = \"dy\"\nlimit = {limit:?}\nbasis = \"3sigma\"\n"
    ))
    .unwrap();
    let v = s.inputs().and_then(|i| check(&i, &reqs)).unwrap();
    let cov = s.inputs().and_then(|i| total_covariance_of(&i, false)).unwrap();
    let last = cov.covariance.t_s.len() - 1;
    let (mean, vc, vn) =
        (cov.covariance.mean[last][1].abs(), cov.constants_variance[last][1], cov.noise_variance[last][1]);
    let m = (((limit - mean) / 3.0).powi(2) - vc).sqrt() / vn.sqrt();
    let a = v.allocation.iter().find(|a| a.group == "accelerometer.bias_instability").unwrap();
    println!(
        "accelerometer.bias_instability: multiple {:.12}, closed form {m:.12}, relative {:.2e} (|mean| {mean:.6} m, vc {vc:.6e}, vn {vn:.6e} m^2)",
        a.multiple,
        rel(a.multiple, m)
    );
    assert_eq!((a.status, a.binding), (AllocationStatus::Limited, Some(0)));
    assert!(rel(a.multiple, m) < 2e-9, "{a:?} vs {m}");
}

/// `at = "max"` is over every RK4 step: `output_every` 1 and 100000 give the same verdict with
/// the noise, and the same allocation.
#[test]
fn a_maximum_with_noise_is_over_every_step_whatever_output_every() {
    let reqs = Requirements::from_toml_str(
        "[[requirement]]\nquantity = \"dvy\"\nat = \"max\"\nlimit = 50.0\nbasis = \"3sigma\"\n\
         [[requirement]]\nquantity = \"attitude_error_norm\"\nat = \"max\"\nlimit = 3.0\nbasis = \"3sigma\"\n",
    )
    .unwrap();
    let dense = constants_and_noise(1).inputs().and_then(|i| check(&i, &reqs)).unwrap();
    let thinned = constants_and_noise(100_000).inputs().and_then(|i| check(&i, &reqs)).unwrap();
    for (a, b) in thinned.results.iter().zip(&dense.results) {
        println!(
            "{}: output_every 100000 {:.15} at {} s, output_every 1 {:.15} at {} s",
            a.name, a.achieved, a.t_s, b.achieved, b.t_s
        );
        assert!(rel(a.achieved, b.achieved) <= 1e-12, "{} vs {}", a.achieved, b.achieved);
        assert_eq!(a.t_s, b.t_s);
    }
    for (a, b) in
        thinned.allocation.iter().chain([&thinned.uniform]).zip(dense.allocation.iter().chain([&dense.uniform]))
    {
        assert_eq!((&a.group, a.status, a.binding), (&b.group, b.status, b.binding));
        assert!(rel(a.multiple, b.multiple) <= 1e-9, "{a:?} vs {b:?}");
    }
}

/// Noise and only value requirements: the noise plays no part (its mean is zero), the verdict is
/// that without noise bit for bit, and no noise group is allocated.
#[test]
fn noise_without_a_three_sigma_requirement_changes_nothing() {
    let reqs = Requirements::from_toml_str(VALUE_ONLY).unwrap();
    let with = constants_and_noise(100).inputs().and_then(|i| check(&i, &reqs)).unwrap();
    let without = article_with(Some(CONSTANTS), 100).inputs().and_then(|i| check(&i, &reqs)).unwrap();
    assert_eq!(with.to_json_string().unwrap(), without.to_json_string().unwrap());
    assert!(with.allocation.iter().all(|a| !NOISE_GROUPS.contains(&a.group.as_str())));
}
