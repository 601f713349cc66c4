//! The aided covariance (issue 20, docs/METHOD.md section 10) against independent references:
//! the discrete Riccati recursion of a double integrator, a three-state truth with a two-state
//! filter's gain, the Schmidt-Kalman filter, free propagation through an outage, and the filter's
//! Monte Carlo against the covariance.
use sins::analysis::{statistics, MonteCarloPlan, Statistics, VarianceBudget};
use sins::Scenario;

/// VRW density 0.6 m/s/sqrt(h) = 0.01 m/s/sqrt(s): q = 1e-4 m^2/s^3.
const Q: f64 = 1e-4;
/// Position fix sigma, m, and interval, s.
const SIGMA: f64 = 2.0;

/// Gravity off, at rest, white acceleration noise and a small initial position spread; `extra`
/// adds keys to `[uncertainty.accelerometer]`, `tail` whole sections.
fn double_integrator(extra: &str, tail: &str) -> Scenario {
    let text = format!(
        "duration_s = 300.0\nstep_s = 0.1\noutput_every = 10\n[gravity]\nmu_m3_s2 = 0.0\n\
         [flight]\n[[flight.segment]]\nduration_s = 300.0\naccel_m_s2 = [0.0, 0.0, 0.0]\n\
         [uncertainty]\ndistribution = \"normal\"\n[uncertainty.initial_errors]\nposition_m = [1.0, 1.0, 1.0]\n\
         [uncertainty.accelerometer]\nvelocity_random_walk_m_s_rt_h = [0.6, 0.6, 0.6]\n{extra}\n\
         [[aiding]]\nkind = \"position\"\nevery_s = 1.0\nsigma_m = [{SIGMA}, {SIGMA}, {SIGMA}]\n{tail}"
    );
    Scenario::from_toml_str(&text).expect("parses")
}

fn stats(s: &Scenario, runs: usize) -> Statistics {
    statistics(&s.inputs().expect("inputs"), &MonteCarloPlan::new(runs, 7, 0)).expect("statistics")
}

type M2 = nalgebra::Matrix2<f64>;
type M3 = nalgebra::Matrix3<f64>;

/// `P+` of a scalar fix `h` with noise `r` and gain `k` (Joseph form).
fn joseph2(p: &M2, k: &nalgebra::Vector2<f64>, r: f64) -> M2 {
    let a = M2::identity() - k * nalgebra::RowVector2::new(1.0, 0.0);
    a * p * a.transpose() + k * k.transpose() * r
}

#[test]
fn double_integrator_posterior_is_the_discrete_riccati_solution() {
    let s = stats(&double_integrator("", ""), 0);
    // The reference: the Riccati recursion of [p, v] with Phi, Q_d over T = 1 s, iterated to its
    // fixed point from the same start (p0 = 1 m^2, v0 = 0).
    let phi = M2::new(1.0, 1.0, 0.0, 1.0);
    let qd = Q * M2::new(1.0 / 3.0, 0.5, 0.5, 1.0);
    let r = SIGMA * SIGMA;
    let mut p = M2::new(1.0, 0.0, 0.0, 0.0);
    let mut posterior = Vec::new();
    for _ in 0..300 {
        let prior = phi * p * phi.transpose() + qd;
        let k = prior.column(0) / (prior[(0, 0)] + r);
        p = joseph2(&prior, &k, r);
        posterior.push(p);
    }
    // Every row (one a second, each a fix time) holds the posterior: the whole transient too.
    for (i, t) in s.covariance.t_s.iter().enumerate().skip(1) {
        let fix = i - 1;
        let (reference, c) = (posterior[fix], &s.covariance.covariance[i]);
        for (got, want) in
            [(c[(0, 0)], reference[(0, 0)]), (c[(3, 3)], reference[(1, 1)]), (c[(0, 3)], reference[(0, 1)])]
        {
            assert!((got - want).abs() <= 1e-9 * want.abs(), "t = {t}: {got} vs {want}");
        }
    }
    // The steady state: the DARE's posterior (its prior propagated from it is the fixed point).
    let last = posterior[299];
    let prior = phi * last * phi.transpose() + qd;
    let k = prior.column(0) / (prior[(0, 0)] + r);
    let again = joseph2(&prior, &k, r);
    assert!((again - last).norm() <= 1e-12 * last.norm(), "converged");
}

#[test]
fn without_fixes_the_free_statistics_stand_bit_for_bit() {
    let free = {
        let text = double_integrator("", "").to_toml_string().expect("toml");
        let mut s = Scenario::from_toml_str(&text).expect("parses");
        s.aiding.clear();
        stats(&s, 0)
    };
    let covered = stats(&double_integrator("", "outages_s = [[0.0, 1000.0]]\n"), 0);
    assert_eq!(covered.covariance.sigma, free.covariance.sigma);
    assert_eq!(covered.covariance.covariance, free.covariance.covariance);
    let aided = covered.aided.expect("aided");
    assert!(aided.fix_times_s.is_empty());
}

#[test]
fn an_unmodelled_bias_makes_the_truth_exceed_the_filter_and_matches_a_three_state_reference() {
    let b = 0.02;
    let bias = format!("bias_m_s2 = [{b}, 0.0, 0.0]");
    let unmodelled =
        stats(&double_integrator(&bias, "[filter]\nestimate = [\"position\", \"velocity\", \"attitude\"]\n"), 0);
    let considered = stats(
        &double_integrator(
            &bias,
            "[filter]\nestimate = [\"position\", \"velocity\", \"attitude\"]\nconsider = [\"accelerometer.bias\"]\n",
        ),
        0,
    );
    // The references: truth [p, v, b], the filter [p, v] (or [p, v, b] with b considered).
    let phi = M3::new(1.0, 1.0, 0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0);
    let mut qd = M3::zeros();
    qd.fixed_view_mut::<2, 2>(0, 0).copy_from(&(Q * M2::new(1.0 / 3.0, 0.5, 0.5, 1.0)));
    let r = SIGMA * SIGMA;
    let h = nalgebra::RowVector3::new(1.0, 0.0, 0.0);
    for (s, consider) in [(&unmodelled, false), (&considered, true)] {
        let mut p = M3::from_diagonal(&nalgebra::Vector3::new(1.0, 0.0, b * b));
        let mut pf = if consider { p } else { M3::from_diagonal(&nalgebra::Vector3::new(1.0, 0.0, 0.0)) };
        for fix in 1..=60 {
            p = phi * p * phi.transpose() + qd;
            let phi_f = if consider { phi } else { M3::new(1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0) };
            pf = phi_f * pf * phi_f.transpose() + qd;
            let mut k = pf * h.transpose() / (pf[(0, 0)] + r);
            k[2] = 0.0;
            let a = M3::identity() - k * h;
            p = a * p * a.transpose() + k * k.transpose() * r;
            pf = a * pf * a.transpose() + k * k.transpose() * r;
            let row = s.covariance.t_s.iter().position(|t| (t - f64::from(fix)).abs() < 1e-9).expect("row");
            let (got, filter) =
                (s.covariance.covariance[row][(0, 0)], s.aided.as_ref().expect("aided").filter_sigma[row][0]);
            assert!((got - p[(0, 0)]).abs() <= 1e-9 * p[(0, 0)], "truth at {fix}: {got} vs {}", p[(0, 0)]);
            assert!((filter * filter - pf[(0, 0)]).abs() <= 1e-9 * pf[(0, 0)], "filter at {fix}");
            if consider {
                assert!((got - filter * filter).abs() <= 1e-9 * got, "the Schmidt filter is honest");
            } else if fix > 5 {
                assert!(got > 1.01 * filter * filter, "the unmodelled bias: truth {got} > filter {}", filter * filter);
            }
        }
    }
}

#[test]
fn an_outage_propagates_freely_from_the_last_fix() {
    let s = stats(&double_integrator("", "outages_s = [[30.5, 45.5]]\n"), 0);
    let phi = |t: f64| M2::new(1.0, t, 0.0, 1.0);
    let qd = |t: f64| Q * M2::new(t * t * t / 3.0, t * t / 2.0, t * t / 2.0, t);
    let row = |t: f64| s.covariance.t_s.iter().position(|x| (x - t).abs() < 1e-9).expect("row");
    let c = &s.covariance.covariance[row(30.0)];
    let last = M2::new(c[(0, 0)], c[(0, 3)], c[(3, 0)], c[(3, 3)]);
    for t in [31.0, 35.0, 40.0, 45.0] {
        let want = phi(t - 30.0) * last * phi(t - 30.0).transpose() + qd(t - 30.0);
        let c = &s.covariance.covariance[row(t)];
        assert!((c[(0, 0)] - want[(0, 0)]).abs() <= 1e-9 * want[(0, 0)], "t = {t}");
        assert!((c[(3, 3)] - want[(1, 1)]).abs() <= 1e-9 * want[(1, 1)], "t = {t}");
    }
    let fixes = &s.aided.as_ref().expect("aided").fix_times_s;
    assert!(!fixes.iter().any(|t| (30.5..45.5).contains(t)));
    assert_eq!(fixes.len(), 300 - 15);
}

#[test]
fn the_filter_monte_carlo_agrees_with_the_covariance() {
    let runs = 2000;
    let s = stats(&double_integrator("bias_m_s2 = [1e-3, 1e-3, 1e-3]", ""), runs);
    let mc = s.monte_carlo.as_ref().expect("monte carlo");
    let aided = s.aided.as_ref().expect("aided");
    let band = 4.0 / (2.0 * (runs as f64 - 1.0)).sqrt();
    for (i, (sigma, mc_sigma)) in s.covariance.sigma.iter().zip(&mc.sigma).enumerate().skip(1) {
        for k in [0, 1, 2, 3, 4, 5] {
            let ratio = mc_sigma[k] / sigma[k];
            assert!((ratio - 1.0).abs() < band, "row {i} component {k}: ratio {ratio}");
        }
    }
    let (nees, dof) = (aided.nees.as_ref().expect("nees"), aided.nees_dof.as_ref().expect("dof"));
    let (last, n) = (nees[nees.len() - 1], dof[dof.len() - 1] as f64);
    assert!((last - n).abs() < 3.0 * (2.0 * n / runs as f64).sqrt(), "NEES {last} over {n} states");
}

#[test]
fn the_budget_with_aiding_sums_to_the_total() {
    let s = double_integrator("bias_m_s2 = [1e-3, 1e-3, 1e-3]", "");
    let budget = VarianceBudget::compute(&s.inputs().expect("inputs"), None).expect("budget");
    let names = &budget.sources;
    assert!(names.contains(&"aiding[0].position.x".to_owned()), "{names:?}");
    for k in 0..6 {
        let sum: f64 = budget.variance.iter().map(|v| v[k]).sum();
        assert!(
            (sum - budget.total[k]).abs() <= 1e-12 * budget.total[k],
            "component {k}: {sum} vs {}",
            budget.total[k]
        );
    }
    let stats = stats(&s, 0);
    let end = stats.covariance.sigma.last().expect("rows");
    assert!((budget.total[0].sqrt() - end[0]).abs() <= 1e-9 * end[0]);
}

/// A vehicle turning at 10 deg/s under a specific force, gravity off, position fixes from an
/// antenna 20 m ahead of the IMU; `filter` is the `[filter]` section.
fn turning_with_antenna(filter: &str) -> Scenario {
    let text = format!(
        "duration_s = 60.0\nstep_s = 0.05\noutput_every = 20\n[gravity]\nmu_m3_s2 = 0.0\n\
         [flight]\n[[flight.segment]]\nduration_s = 60.0\naccel_m_s2 = [2.0, 9.8, 0.0]\nrate_deg_s = [0.0, 3.0, 10.0]\n\
         [uncertainty]\ndistribution = \"normal\"\n[uncertainty.initial_errors]\nposition_m = [1.0, 1.0, 1.0]\n\
         velocity_m_s = [0.1, 0.1, 0.1]\nattitude_deg = [1.0, 1.0, 1.0]\n\
         [uncertainty.gyro]\nbias_deg_h = [10.0, 10.0, 10.0]\nangle_random_walk_deg_rt_h = [0.1, 0.1, 0.1]\n\
         [uncertainty.accelerometer]\nbias_m_s2 = [1e-3, 1e-3, 1e-3]\nvelocity_random_walk_m_s_rt_h = [0.05, 0.05, 0.05]\n\
         [[aiding]]\nkind = \"position\"\nevery_s = 1.0\nsigma_m = [0.05, 0.05, 0.05]\nlever_arm_m = [20.0, 0.0, 0.0]\n{filter}"
    );
    Scenario::from_toml_str(&text).expect("parses")
}

#[test]
fn a_modelled_lever_arm_keeps_the_filter_consistent_and_an_ignored_one_does_not() {
    let runs = 2000;
    let band = |n: f64| 3.0 * (2.0 * n / runs as f64).sqrt();
    let sigma_band = 4.0 / (2.0 * (runs as f64 - 1.0)).sqrt();
    let modelled = stats(&turning_with_antenna(""), runs);
    let ignored = stats(&turning_with_antenna("[filter]\nmodel_lever_arm = false\n"), runs);
    for (s, honest) in [(&modelled, true), (&ignored, false)] {
        let mc = s.monte_carlo.as_ref().expect("monte carlo");
        let aided = s.aided.as_ref().expect("aided");
        let last = s.covariance.sigma.len() - 1;
        // The Monte Carlo follows the true covariance either way: it predicts the inconsistency.
        for k in [0, 1, 2, 3, 4, 5, 9, 10, 11] {
            let ratio = mc.sigma[last][k] / s.covariance.sigma[last][k];
            assert!((ratio - 1.0).abs() < sigma_band, "component {k}: MC / true {ratio} (honest {honest})");
        }
        let (nees, n) = (aided.nees.as_ref().expect("nees")[last], aided.nees_dof.as_ref().expect("dof")[last] as f64);
        let ratios: Vec<f64> =
            [0, 1, 2, 9, 10, 11].iter().map(|&k| s.covariance.sigma[last][k] / aided.filter_sigma[last][k]).collect();
        let worst = ratios.iter().copied().fold(0.0, f64::max);
        if honest {
            assert!((nees - n).abs() < band(n), "NEES {nees} over {n} states");
            assert!((worst - 1.0).abs() < 1e-9, "the filter models everything: P = P_f ({ratios:?})");
        } else {
            assert!(nees > n + 10.0 * band(n), "ignoring the lever arm: NEES {nees} over {n} states");
            assert!(worst > 1.1, "true over filter sigma {ratios:?}");
        }
    }
}

/// The error of the double integrator's scenario with `aiding` as its `[[aiding]]` (and `rest`).
fn refused(aiding: &str, rest: &str, runs: (usize, usize)) -> String {
    let text = format!(
        "duration_s = 20.0\nstep_s = 0.1\n[gravity]\nmu_m3_s2 = 0.0\n[flight]\n[[flight.segment]]\nduration_s = 20.0\n\
         accel_m_s2 = [0.0, 0.0, 0.0]\n[uncertainty]\ndistribution = \"normal\"\n[uncertainty.accelerometer]\n\
         bias_m_s2 = [1e-3, 1e-3, 1e-3]\n{aiding}\n{rest}"
    );
    let inputs = match Scenario::from_toml_str(&text).and_then(|s| s.inputs()) {
        Ok(inputs) => inputs,
        Err(e) => return e.to_string(),
    };
    match statistics(&inputs, &MonteCarloPlan::new(runs.0, 1, runs.1)) {
        Ok(_) => panic!("accepted: {aiding} {rest}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_aiding_is_refused_naming_the_key_and_the_index() {
    let fix = "[[aiding]]\nkind = \"position\"\nevery_s = 1.0\nsigma_m = 1.0\n";
    for (aiding, rest, runs, names) in [
        (
            "[[aiding]]\nkind = \"position\"\nevery_s = 0.15\nsigma_m = 1.0\n",
            "",
            (0, 0),
            vec!["aiding[0].every_s", "off the step grid"],
        ),
        ("[[aiding]]\nkind = \"gnss\"\nevery_s = 1.0\nsigma_m = 1.0\n", "", (0, 0), vec!["aiding[0].kind", "gnss"]),
        (
            "[[aiding]]\nkind = \"position\"\nevery_s = 1.0\nsigma_m = [1.0, 0.0, 1.0]\n",
            "",
            (0, 0),
            vec!["aiding[0].sigma_m[1]"],
        ),
        (
            "[[aiding]]\nkind = \"position\"\nevery_s = 1.0\nsigma_m = [1.0, nan, 1.0]\n",
            "",
            (0, 0),
            vec!["aiding[0].sigma_m[1]", "not finite"],
        ),
        (
            "[[aiding]]\nkind = \"velocity\"\nevery_s = 1.0\nsigma_m = 1.0\n",
            "",
            (0, 0),
            vec!["aiding[0].sigma_m", "sigma_m_s"],
        ),
        (&format!("{fix}outages_s = [[5.0, 5.0]]\n"), "", (0, 0), vec!["aiding[0].outages_s[0][1]"]),
        (
            fix,
            "[filter]\nestimate = [\"position\", \"velocity\", \"attitude\", \"gyro.bais\"]\n",
            (0, 0),
            vec!["filter.estimate[3]", "gyro.bais"],
        ),
        (fix, "[filter]\nestimate = [\"position\", \"gyro.scale\"]\n", (0, 0), vec!["filter.estimate[1]", "no spread"]),
        (
            &format!("{fix}[[aiding]]\nkind = \"attitude\"\nevery_s = 1.0\nsigma_arcsec = 5.0\n"),
            "[filter]\nestimate = [\"position\", \"velocity\"]\n",
            (0, 0),
            vec!["aiding[1].kind", "attitude"],
        ),
        (
            "[[aiding]]\nkind = \"zero_velocity\"\nevery_s = 1.0\nsigma_m_s = 0.01\n",
            "",
            (0, 0),
            vec!["aiding[0].start_s", "hold"],
        ),
        (fix, "", (0, 10), vec!["nonlinear_runs", "closed loop"]),
        ("", "[filter]\nconsider = [\"accelerometer.bias\"]\n", (0, 0), vec!["filter", "[[aiding]]"]),
    ] {
        let message = refused(aiding, rest, runs);
        for name in names {
            assert!(message.contains(name), "{name} not in: {message}");
        }
    }
}

#[test]
fn zero_velocity_fixes_fall_in_the_hold_segments() {
    let text = "duration_s = 30.0\nstep_s = 0.1\n[flight]\n[[flight.segment]]\nduration_s = 10.0\nhold = true\n\
        [[flight.segment]]\nduration_s = 20.0\naccel_m_s2 = [10.0, 0.0, 0.0]\n[launch]\nlatitude_deg = 45.0\n\
        longitude_deg = 10.0\nazimuth_deg = 90.0\n[initial]\nattitude_deg = [0.0, 80.0, 0.0]\n[uncertainty]\ndistribution = \"normal\"\n\
        [uncertainty.accelerometer]\nbias_m_s2 = [1e-3, 1e-3, 1e-3]\n[uncertainty.initial_errors]\nvelocity_m_s = [0.1, 0.1, 0.1]\n\
        [[aiding]]\nkind = \"zero_velocity\"\nevery_s = 0.5\nsigma_m_s = 0.01\n";
    let s = stats(&Scenario::from_toml_str(text).expect("parses"), 0);
    let fixes = &s.aided.as_ref().expect("aided").fix_times_s;
    assert_eq!(fixes.len(), 20, "{fixes:?}");
    assert!(fixes.iter().all(|t| *t <= 10.0 + 1e-9));
    // At rest on the pad the velocity relative to the Earth is held near its fix sigma.
    let row = s.covariance.t_s.iter().position(|t| (t - 10.0).abs() < 1e-9).expect("row");
    assert!(s.covariance.sigma[row][3] < 0.02, "{:?}", s.covariance.sigma[row]);
}

/// The launch of the example, its errors as 1-sigma, with GNSS position fixes at 1 Hz (north, east,
/// up sigmas) and an outage.
fn aided_launch() -> Scenario {
    let text = "duration_s = 100.0\nstep_s = 0.01\noutput_every = 50\n[launch]\nlatitude_deg = 45.9\n\
        longitude_deg = 63.3\nheight_m = 90.0\nazimuth_deg = 65.0\n[initial]\nattitude_deg = [0.0, 88.0, 0.0]\n\
        [[flight.segment]]\nduration_s = 30.0\nhold = true\n[[flight.segment]]\nduration_s = 70.0\n\
        accel_m_s2 = [25.0, 0.0, 0.0]\nrate_deg_s = [0.0, 0.0, -0.35]\n[uncertainty]\ndistribution = \"normal\"\n\
        [uncertainty.initial_errors]\nposition_m = [1.0, 1.0, 1.0]\nattitude_deg = [0.05, 0.01, 0.01]\n\
        [uncertainty.accelerometer]\nbias_m_s2 = [1e-3, 1e-3, 1e-3]\nscale = [1e-4, 1e-4, 1e-4]\n\
        velocity_random_walk_m_s_rt_h = [0.03, 0.03, 0.03]\n[uncertainty.gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\n\
        angle_random_walk_deg_rt_h = [0.05, 0.05, 0.05]\n\
        [[aiding]]\nkind = \"position\"\nevery_s = 1.0\nsigma_m = [3.0, 3.0, 5.0]\nlever_arm_m = [2.0, 0.0, 0.0]\n\
        outages_s = [[60.0, 80.0]]\n";
    Scenario::from_toml_str(text).expect("parses")
}

#[test]
fn requirements_with_aiding_read_the_true_covariance_on_the_ground() {
    let s = aided_launch();
    let inputs = s.inputs().expect("inputs");
    let stats = statistics(&inputs, &MonteCarloPlan::default()).expect("statistics");
    let earth = stats.earth.as_ref().expect("on the ground");
    let requirements = sins::analysis::Requirements::from_toml_str(
        "[[requirement]]\nquantity = \"north\"\nbasis = \"3sigma\"\nlimit = 100.0\n\
         [[requirement]]\nquantity = \"dx\"\nbasis = \"3sigma\"\nlimit = 100.0\nat = 50.0\n",
    )
    .expect("requirements");
    let verdict = sins::analysis::check(&inputs, &requirements).expect("verdict");
    let last = earth.t_s.len() - 1;
    let north = sins::run::EARTH_CSV_HEADER[1..].iter().position(|c| *c == "dnorth").expect("north");
    let want = 3.0 * earth.sigma[last][north];
    assert!((verdict.results[0].achieved - want).abs() <= 1e-9 * want, "{} vs {want}", verdict.results[0].achieved);
    let row = stats.covariance.t_s.iter().position(|t| (t - 50.0).abs() < 1e-9).expect("row");
    let want = 3.0 * stats.covariance.sigma[row][0];
    assert!((verdict.results[1].achieved - want).abs() <= 1e-9 * want);
    // The uniform allocation of a requirement met with room to spare scales every group up.
    assert!(verdict.all_met());
    let refused = sins::analysis::Requirements::from_toml_str(
        "[[requirement]]\nquantity = \"dx\"\nbasis = \"value\"\nlimit = 100.0\n",
    )
    .expect("requirements");
    let message = sins::analysis::check(&inputs, &refused).expect_err("value with aiding").to_string();
    assert!(message.contains("requirement[0].basis"), "{message}");
}
