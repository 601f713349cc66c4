//! Statistics of the errors (linear propagation and Monte Carlo through the sensitivities, the
//! nonlinear Monte Carlo) and the requirements verdict built on them.
use nalgebra::Vector3;
use sins::analysis::{check, statistics, AllocationStatus, Inputs, MonteCarloPlan, Requirements};
use sins::analysis::{
    covariance, draw_samples, monte_carlo, nonlinear_monte_carlo, Distribution, MonteCarloOptions, OutputRows,
    Uncertainty,
};
use sins::io::UncertaintySpec;
use sins::run::{Sensitivity, COMPONENTS, GROUPS};
use sins::units::DEG;
use sins::{AttitudeError, BodyInputs, Flight, InitialAttitude, Problem, Scenario, SinsError, TriadErrors};

/// A flight turning about all three axes, article's sensor table as present values.
fn tumbling_problem() -> Problem {
    let flight = Flight::from_fn(|t| BodyInputs {
        accel_m_s2: Vector3::new(25.0 + 3.0 * (0.3 * t).sin(), 2.0 * (0.2 * t).cos(), -1.5 + 0.5 * (0.7 * t).sin()),
        rate_rad_s: Vector3::new(0.05 * (0.5 * t).sin(), 0.03 + 0.01 * (0.4 * t).cos(), -0.04 * (0.1 * t).cos()),
    });
    let mut p = Problem::new(flight, 30.0, 0.05);
    p.output_every = 10;
    p.attitude = InitialAttitude::Angles(Vector3::new(0.2, 0.6, -0.4));
    p.accelerometer = TriadErrors::accelerometer([0.01; 3], [0.01; 3], [1.0; 6]);
    p.gyro = TriadErrors::gyro([1.0; 3], [0.01; 3], [1.0; 6]);
    p.initial_errors.attitude = AttitudeError::Angles(Vector3::new(0.05 * DEG, -0.1 * DEG, 0.02 * DEG));
    p
}

/// The article's sensor table as 1-sigma (or half-widths), with initial errors.
fn article_table(distribution: Distribution) -> UncertaintySpec {
    let toml = format!(
        "distribution = \"{}\"\n\
         [accelerometer]\nbias_m_s2 = [0.01, 0.01, 0.01]\nscale = [0.01, 0.01, 0.01]\nnonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n\
         [gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\nscale = [0.01, 0.01, 0.01]\nnonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n\
         [initial_errors]\nposition_m = [10.0, 10.0, 10.0]\nvelocity_m_s = [0.1, 0.1, 0.1]\nattitude_deg = [0.05, 0.05, 0.05]\n",
        if distribution == Distribution::Normal { "normal" } else { "uniform" }
    );
    toml::from_str(&toml).unwrap()
}

#[test]
fn covariance_and_a_100000_sample_monte_carlo_agree_within_sampling_error() {
    let problem = tumbling_problem();
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    for distribution in [Distribution::Normal, Distribution::Uniform] {
        let uncertainty = article_table(distribution).to_uncertainty().unwrap();
        let mean = uncertainty.mean_for(&problem).unwrap();
        let cov = covariance(&sensitivity, &mean, &uncertainty);
        let rows = vec![sensitivity.len() / 3, sensitivity.last()];
        let runs = 100_000;
        let mc = monte_carlo(
            &sensitivity,
            &mean,
            &uncertainty,
            &OutputRows::Indices(rows.clone()),
            &MonteCarloOptions::new(runs, 42),
        )
        .unwrap();
        // The relative standard error of a sample standard deviation is about 1/sqrt(2N) (normal
        // samples; the components are sums of many parameters, so nearly normal for the uniform
        // too). Five of them, plus 2e-3 for what the covariance linearises: the (1 + k) phi
        // products and the angles (9).
        #[allow(clippy::cast_precision_loss)]
        let standard_error = 1.0 / (2.0 * runs as f64).sqrt();
        let tolerance = 5.0 * standard_error + 2e-3;
        let (mut worst, mut worst_at) = (0.0_f64, String::new());
        for (i, &row) in rows.iter().enumerate() {
            for (c, name) in COMPONENTS.iter().enumerate() {
                let (linear, sampled) = (cov.sigma[row][c], mc.sigma[i][c]);
                let relative = (sampled - linear).abs() / linear;
                if relative > worst {
                    worst = relative;
                    worst_at = format!("{name} at t = {} s", mc.t_s[i]);
                }
                assert!(
                    relative < tolerance,
                    "{distribution:?} t = {} s {name}: covariance {linear:e}, Monte Carlo {sampled:e} ({relative:.4})",
                    mc.t_s[i]
                );
                // The sample mean is the linear model at the mean, within its standard error.
                #[allow(clippy::cast_precision_loss)]
                let mean_error = linear / (runs as f64).sqrt();
                let gap = (mc.mean[i][c] - cov.mean[row][c]).abs();
                assert!(
                    gap < 5.0 * mean_error + 2e-3 * linear,
                    "{distribution:?} {name} mean: {gap:e} vs {mean_error:e}"
                );
            }
        }
        println!("{distribution:?}: worst relative sigma difference {worst:.5}, {worst_at} (1/sqrt(2N) = {standard_error:.5})");
    }
}

#[test]
fn monte_carlo_is_reproducible_with_its_seed() {
    let problem = tumbling_problem();
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    let uncertainty = article_table(Distribution::Normal).to_uncertainty().unwrap();
    let mean = uncertainty.mean_for(&problem).unwrap();
    let options = MonteCarloOptions { runs: 5000, seed: 7, keep: 3, progress: None, cancel: None, products: false };
    let a = monte_carlo(&sensitivity, &mean, &uncertainty, &OutputRows::Last, &options).unwrap();
    let b = monte_carlo(&sensitivity, &mean, &uncertainty, &OutputRows::Last, &options).unwrap();
    assert_eq!(a, b, "bit for bit with the same seed");
    assert_eq!(a.samples.len(), 3);
    let c =
        monte_carlo(&sensitivity, &mean, &uncertainty, &OutputRows::Last, &MonteCarloOptions { seed: 8, ..options })
            .unwrap();
    assert_ne!(a.sigma, c.sigma);
    // Sample i is the same however the samples are requested.
    let all = draw_samples(&mean, &uncertainty, 7, 0, 5000);
    assert_eq!(draw_samples(&mean, &uncertainty, 7, 3000, 1)[0], all[3000]);
    assert_eq!(draw_samples(&mean, &uncertainty, 7, 2047, 3), all[2047..2050].to_vec());
    // The kept samples are the first samples pushed through S exactly.
    let first = sensitivity.components(sensitivity.last(), &sensitivity.map.exact(&all[0]));
    for (kept, direct) in a.samples[0][0].iter().zip(first) {
        assert!((kept - direct).abs() <= 1e-12 * direct.abs(), "{kept} vs {direct}");
    }
}

#[test]
fn nonlinear_monte_carlo_agrees_with_the_linear_one_for_the_articles_table() {
    // The article's example with its sensor table as present values and as 1-sigma, and the same
    // 200 samples through the exact error and through S: their spreads within 5 %.
    let mut scenario = sins::article::article_example();
    scenario.uncertainty = Some(article_table(Distribution::Normal));
    if let Some(u) = scenario.uncertainty.as_mut() {
        u.initial_errors = sins::io::InitialErrorsSpec::default();
    }
    // A coarser step than the example's keeps the test quick; both runs share the grid.
    scenario.step_s = 0.1;
    scenario.output_every = 10;
    let problem = scenario.to_problem().unwrap();
    let uncertainty = scenario.uncertainty_si().unwrap().unwrap();
    let mean = uncertainty.mean_for(&problem).unwrap();
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    let options = MonteCarloOptions::new(200, 2018);
    let linear = monte_carlo(&sensitivity, &mean, &uncertainty, &OutputRows::All, &options).unwrap();
    let exact = nonlinear_monte_carlo(&problem, &mean, &uncertainty, &options).unwrap();
    assert_eq!(linear.t_s, exact.t_s);
    let last = linear.rows.len() - 1;
    let mut report = Vec::new();
    // Position, velocity, pitch and phi at the end; dpsi, dgamma are left out, as the example
    // starts at pitch 89 deg where they are ill-defined (docs/METHOD.md section 5).
    for c in [0, 1, 2, 3, 4, 5, 7, 9, 10, 11] {
        let (l, e) = (linear.sigma[last][c], exact.sigma[last][c]);
        let relative = (e - l).abs() / l;
        report.push(format!("{} {relative:.4}", COMPONENTS[c]));
        assert!(relative < 0.05, "{}: linear sigma {l:e}, nonlinear {e:e}", COMPONENTS[c]);
    }
    println!("nonlinear vs linear Monte Carlo sigma at the end: {}", report.join(", "));
}

#[test]
fn uncertainty_section_parses_checks_and_round_trips() {
    let text = "duration_s = 10.0\nstep_s = 0.1\n[flight]\n[[flight.segment]]\nduration_s = 10.0\naccel_m_s2 = [10.0, 0.0, 0.0]\n\
                [uncertainty]\ndistribution = \"uniform\"\n[uncertainty.gyro]\nbias_deg_h = [1.0, 2.0, 3.0]\n\
                [uncertainty.initial_errors]\nrotation_rad = [0.001, 0.0, 0.0]\n";
    let s = Scenario::from_toml_str(text).unwrap();
    let u = s.uncertainty_si().unwrap().unwrap();
    assert_eq!(u.distribution, Distribution::Uniform);
    assert!((u.spread_si[13] - 2.0 * sins::units::DEG_PER_H).abs() < 1e-20);
    assert!((u.spread_si[30] - 0.001).abs() < 1e-18);
    let back = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, s);
    // A zero initial attitude error takes the uncertainty's parametrization.
    let mean = u.mean_for(&s.to_problem().unwrap()).unwrap();
    assert_eq!(mean.attitude, sins::run::AttitudeParametrization::Rotation);

    let base = "duration_s = 10.0\nstep_s = 0.1\n[flight]\n[[flight.segment]]\nduration_s = 10.0\n";
    for (extra, what) in [
        ("[uncertainty]\n[uncertainty.gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\n", "distribution is required"),
        ("[uncertainty]\ndistribution = \"gauss\"\n", "unknown distribution"),
        (
            "[uncertainty]\ndistribution = \"normal\"\n[uncertainty.gyro]\nbias_deg_hr = [1.0, 1.0, 1.0]\n",
            "unknown key",
        ),
    ] {
        assert!(matches!(Scenario::from_toml_str(&format!("{base}{extra}")), Err(SinsError::Parse { .. })), "{what}");
    }
    let negative = Scenario::from_toml_str(&format!(
        "{base}[uncertainty]\ndistribution = \"normal\"\n[uncertainty.accelerometer]\nscale = [0.0, -1e-3, 0.0]\n"
    ))
    .unwrap();
    match negative.uncertainty_si() {
        Err(SinsError::OutOfRange { field, .. }) => assert_eq!(field, "uncertainty.accelerometer.scale[1]"),
        other => panic!("{other:?}"),
    }
    let both = "[uncertainty]\ndistribution = \"normal\"\n[uncertainty.initial_errors]\nattitude_deg = [1.0, 0.0, 0.0]\nrotation_rad = [0.0, 0.0, 0.0]\n";
    assert!(matches!(
        Scenario::from_toml_str(&format!("{base}{both}")).unwrap().uncertainty_si(),
        Err(SinsError::Invalid { .. })
    ));
    let mismatch = format!("{base}[initial_errors]\nattitude_deg = [0.1, 0.0, 0.0]\n[uncertainty]\ndistribution = \"normal\"\n[uncertainty.initial_errors]\nrotation_rad = [0.001, 0.0, 0.0]\n");
    let s = Scenario::from_toml_str(&mismatch).unwrap();
    assert!(matches!(
        s.uncertainty_si().unwrap().unwrap().mean_for(&s.to_problem().unwrap()),
        Err(SinsError::Invalid { .. })
    ));
    assert!(matches!(
        Scenario::from_toml_str(base).unwrap().inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(0, 0, 0))),
        Err(SinsError::Invalid { .. })
    ));
}

#[test]
fn statistics_csv_has_the_covariance_and_the_monte_carlo_columns() {
    let problem = tumbling_problem();
    let uncertainty = article_table(Distribution::Normal).to_uncertainty().unwrap();
    let stats =
        statistics(&Inputs::new(problem.clone()).with_uncertainty(uncertainty), &MonteCarloPlan::new(500, 1, 0))
            .unwrap();
    let mut csv = Vec::new();
    stats.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.starts_with(
        "t,sigma_dx,sigma_dy,sigma_dz,sigma_dvx,sigma_dvy,sigma_dvz,sigma_dpsi,sigma_dtheta,sigma_dgamma,\
         sigma_phi_x,sigma_phi_y,sigma_phi_z,mean_dx"
    ));
    assert!(header.contains(",mc_sigma_dx,") && header.ends_with("mc_sigma_phi_z"));
    assert_eq!(text.lines().count(), 1 + stats.covariance.t_s.len());
    // A Monte Carlo needs two runs.
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    let mean = uncertainty.mean_for(&problem).unwrap();
    assert!(matches!(
        monte_carlo(&sensitivity, &mean, &uncertainty, &OutputRows::Last, &MonteCarloOptions::new(1, 0)),
        Err(SinsError::CountOutOfRange { field, value: 1, .. }) if field == "runs"
    ));
    assert!(monte_carlo(
        &sensitivity,
        &mean,
        &uncertainty,
        &OutputRows::Indices(vec![10_000]),
        &MonteCarloOptions::new(10, 0)
    )
    .is_err());
}

/// Biases only: the errors are then exactly linear in the article's parameters.
fn bias_problem() -> Problem {
    let mut p = tumbling_problem();
    p.accelerometer = TriadErrors::accelerometer([0.01, -0.02, 0.005], [0.0; 3], [0.0; 6]);
    p.gyro = TriadErrors::gyro([1.0, -0.5, 2.0], [0.0; 3], [0.0; 6]);
    p.initial_errors.attitude = AttitudeError::Angles(Vector3::zeros());
    p
}

#[test]
fn verdict_margins_and_allocation_follow_the_linear_model() {
    let problem = bias_problem();
    let h = problem.run_linear().unwrap();
    let last = h.len() - 1;
    let achieved = h.dr_m[last].norm();
    let max_dx = h.dr_m.iter().map(|v| v.x.abs()).fold(0.0, f64::max);
    let text = format!(
        "[[requirement]]\nname = \"final position\"\nquantity = \"position_error_norm\"\nlimit = {}\n\
         [[requirement]]\nquantity = \"dx\"\nat = \"max\"\nlimit = {}\n",
        2.0 * achieved,
        0.5 * max_dx
    );
    let requirements = Requirements::from_toml_str(&text).unwrap();
    let verdict = check(&Inputs::new(problem.clone()), &requirements).unwrap();
    let (first, second) = (&verdict.results[0], &verdict.results[1]);
    assert!((first.achieved - achieved).abs() < 1e-9 * achieved);
    assert!((first.ratio - 0.5).abs() < 1e-9 && first.met && (first.margin - achieved).abs() < 1e-9 * achieved);
    assert!((second.achieved - max_dx).abs() < 1e-9 * max_dx && !second.met);
    assert!(!verdict.all_met());
    // Uniform scaling of biases scales every error: the multiple is the smallest limit / achieved.
    assert_eq!(verdict.uniform.status, AllocationStatus::Limited);
    assert!((verdict.uniform.multiple - 0.5).abs() < 1e-6, "{}", verdict.uniform.multiple);
    assert_eq!(verdict.uniform.binding, Some(1));
    let groups: Vec<&str> = verdict.allocation.iter().map(|a| a.group.as_str()).collect();
    assert_eq!(groups, ["accelerometer.bias", "gyro.bias"]);
    let json = verdict.to_json_string().unwrap();
    assert!(json.contains("\"status\": \"limited\""));
    let table = verdict.to_string();
    assert!(table.contains("final position") && table.contains("NOT MET"), "{table}");

    // One group alone: its multiple is limit / achieved of its own contribution.
    let mut accel_only = problem.clone();
    accel_only.gyro = TriadErrors::ZERO;
    let h = accel_only.run_linear().unwrap();
    let reqs = Requirements::from_toml_str(&format!(
        "[[requirement]]\nquantity = \"velocity_error_norm\"\nlimit = {}\n",
        3.0 * h.dv_m_s[last].norm()
    ))
    .unwrap();
    let verdict = check(&Inputs::new(accel_only.clone()), &reqs).unwrap();
    assert!(verdict.all_met());
    assert_eq!(verdict.allocation.len(), 1);
    assert!((verdict.allocation[0].multiple - 3.0).abs() < 1e-6, "{:?}", verdict.allocation[0]);
}

#[test]
fn three_sigma_requirements_use_the_covariance() {
    let mut problem = bias_problem();
    problem.accelerometer = TriadErrors::ZERO;
    problem.gyro = TriadErrors::ZERO;
    let spec: UncertaintySpec =
        toml::from_str("distribution = \"normal\"\n[accelerometer]\nbias_m_s2 = [0.01, 0.01, 0.01]\n").unwrap();
    let uncertainty: Uncertainty = spec.to_uncertainty().unwrap();
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    let mean = uncertainty.mean_for(&problem).unwrap();
    let sigma_dz = covariance(&sensitivity, &mean, &uncertainty).sigma[sensitivity.last()][2];
    let reqs = Requirements::from_toml_str(&format!(
        "[[requirement]]\nquantity = \"dz\"\nlimit = {}\nbasis = \"3sigma\"\n",
        6.0 * sigma_dz
    ))
    .unwrap();
    let verdict = check(&Inputs { uncertainty: Some(uncertainty), ..Inputs::new(problem.clone()) }, &reqs).unwrap();
    assert!((verdict.results[0].achieved - 3.0 * sigma_dz).abs() < 1e-9 * sigma_dz);
    assert_eq!(verdict.allocation.len(), 1, "only the uncertain group has a size");
    assert_eq!(verdict.allocation[0].group, GROUPS[0].0);
    assert!((verdict.allocation[0].multiple - 2.0).abs() < 1e-6);
    // Without an uncertainty a 3-sigma requirement is refused, naming it.
    match check(&Inputs::new(problem.clone()), &reqs) {
        Err(SinsError::Invalid { field, .. }) => assert_eq!(field, "requirement[0].basis"),
        other => panic!("{other:?}"),
    }
}
