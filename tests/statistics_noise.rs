//! The statistics with the sensor noise (issue 9): the covariance is the total of the random
//! constants and the noise, the linear Monte Carlo samples both, the exact-error Monte Carlo drives
//! the SINS by the same noise realisations; without noise everything is as before, bit for bit.
use sins::analysis::{
    covariance, draw_samples, exact_monte_carlo, linearity_warnings, monte_carlo, statistics, statistics_with_parts,
    Inputs, MonteCarloOptions, MonteCarloPlan, OutputRows,
};
use sins::analysis::{noise_monte_carlo, NominalSteps};
use sins::analysis::{total_covariance, NoiseCovariance};
use sins::model::NoiseModel;
use sins::run::{Sensitivity, COMPONENTS};
use sins::Scenario;

const TACTICAL: &str = "[uncertainty.gyro]\nangle_random_walk_deg_rt_h = [0.15, 0.15, 0.15]\n\
    bias_instability_deg_h = [1.0, 1.0, 1.0]\nbias_correlation_s = [100.0, 100.0, 100.0]\n\
    rate_random_walk_deg_h_rt_h = [2.0, 2.0, 2.0]\n[uncertainty.accelerometer]\n\
    velocity_random_walk_ug_rt_hz = [50.0, 50.0, 50.0]\nbias_instability_ug = [100.0, 100.0, 100.0]\n\
    bias_correlation_s = [300.0, 300.0, 300.0]\nacceleration_random_walk_m_s2_rt_h = [3e-3, 3e-3, 3e-3]\n";

/// Random constants added to the noise sections of [`TACTICAL`].
const CONSTANTS: &str = "bias_deg_h = [1.0, 1.0, 1.0]\nscale = [1e-3, 1e-3, 1e-3]\n";

/// A 40 s turning flight (pitch away from 90 deg, so every component is defined), `[uncertainty]`
/// given by `text` after `distribution`.
fn turning(text: &str) -> Scenario {
    let text = format!(
        "duration_s = 40.0\nstep_s = 0.1\noutput_every = 5\n[initial]\nattitude_deg = [10.0, 60.0, -20.0]\n\
         [gyro]\nbias_deg_h = [2.0, -1.0, 0.5]\n\
         [flight]\n[[flight.segment]]\nduration_s = 20.05\naccel_m_s2 = [20.0, 1.0, -2.0]\nrate_deg_s = [3.0, -2.0, 5.0]\n\
         [[flight.segment]]\nduration_s = 19.95\naccel_m_s2 = [5.0, -3.0, 4.0]\nrate_deg_s = [-4.0, 6.0, 1.0]\n\
         [uncertainty]\ndistribution = \"normal\"\n{text}"
    );
    Scenario::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn with_constants(noise: &str) -> String {
    noise.replacen("[uncertainty.gyro]\n", &format!("[uncertainty.gyro]\n{CONSTANTS}"), 1)
}

#[test]
fn the_statistics_sigma_is_the_total_covariance_and_its_parts_add_up() {
    let s = turning(&with_constants(TACTICAL));
    let (stats, parts) =
        s.inputs().and_then(|i| statistics_with_parts(&i, &MonteCarloPlan::new(0, 0, 0), None)).unwrap();
    let problem = s.to_problem().unwrap();
    let uncertainty = s.uncertainty_si().unwrap().unwrap();
    let mean = uncertainty.mean_for(&problem).unwrap();
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    let noise = NoiseCovariance::compute(&problem, &s.noise_si().unwrap()).unwrap();
    let total = total_covariance(&sensitivity, &mean, &uncertainty, &noise).unwrap();
    assert_eq!(stats.covariance, total.covariance);
    assert_eq!(parts.constants, total.constants_variance);
    assert_eq!(parts.noise, total.noise_variance);
    assert_eq!(parts.t_s, stats.covariance.t_s);
    let last = stats.covariance.t_s.len() - 1;
    let share: Vec<String> = [0, 3, 9]
        .iter()
        .map(|&c| format!("{} {:.3}", COMPONENTS[c], parts.noise[last][c] / stats.covariance.sigma[last][c].powi(2)))
        .collect();
    println!("noise share of the variance at the end: {}", share.join(", "));
    for c in 0..12 {
        assert!(parts.noise[last][c] > 0.0 && parts.constants[last][c] > 0.0, "{c}");
    }
    // The scenario entry point gives the same.
    assert_eq!(
        s.inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(0, 0, 0))).unwrap().covariance,
        total.covariance
    );
}

#[test]
fn the_monte_carlo_with_noise_at_chosen_rows_is_that_of_every_row() {
    let s = turning(&with_constants(TACTICAL));
    let runs = 300;
    let all = s.inputs().and_then(|i| statistics_with_parts(&i, &MonteCarloPlan::new(runs, 5, 0), None)).unwrap().0;
    let mc_all = all.monte_carlo.as_ref().unwrap();
    let last = all.covariance.t_s.len() - 1;
    let mid = last / 2;
    // Several rows: the samples stepped forward, bit for bit those of every row.
    let (some, _) = s
        .inputs()
        .and_then(|i| {
            statistics_with_parts(&i, &MonteCarloPlan::new(runs, 5, 0).at(OutputRows::Indices(vec![last, mid])), None)
        })
        .unwrap();
    let mc = some.monte_carlo.as_ref().unwrap();
    assert_eq!(mc.rows, vec![last, mid]);
    for (i, r) in [last, mid].into_iter().enumerate() {
        assert_eq!(mc.mean[i], mc_all.mean[r]);
        assert_eq!(mc.sigma[i], mc_all.sigma[r]);
        assert_eq!(some.covariance.sigma[i], all.covariance.sigma[r]);
        assert_eq!(some.covariance.mean[i], all.covariance.mean[r]);
        assert_eq!(some.covariance.t_s[i], all.covariance.t_s[r]);
    }
    // One row: the weighted sum of the noise (the discrete adjoint), the same to rounding.
    let (end, parts) = s
        .inputs()
        .and_then(|i| statistics_with_parts(&i, &MonteCarloPlan::new(runs, 5, 0).at(OutputRows::Last), None))
        .unwrap();
    let mc_end = end.monte_carlo.as_ref().unwrap();
    assert_eq!(end.covariance.sigma, vec![all.covariance.sigma[last]]);
    assert_eq!(parts.t_s, vec![all.covariance.t_s[last]]);
    let mut worst = 0.0_f64;
    for c in 0..12 {
        for (x, y) in [(mc_end.mean[0][c], mc_all.mean[last][c]), (mc_end.sigma[0][c], mc_all.sigma[last][c])] {
            let scale = mc_all.sigma[last][c];
            worst = worst.max((x - y).abs() / scale);
        }
    }
    println!("OutputRows::Last against OutputRows::All's last row: largest difference {worst:.2e} sigma");
    assert!(worst < 1e-10, "{worst}");
    // The sample sigma agrees with the total covariance's within sampling error.
    let bound = 3.0 / (2.0 * runs as f64).sqrt() + 2e-3;
    for c in [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11] {
        let ratio = mc_all.sigma[last][c] / all.covariance.sigma[last][c];
        assert!((ratio - 1.0).abs() < bound, "{}: {ratio}", COMPONENTS[c]);
    }
}

#[test]
fn without_noise_the_statistics_are_those_of_the_constants_bit_for_bit() {
    let s = turning(CONSTANTS.replace("bias_deg_h", "[uncertainty.gyro]\nbias_deg_h").as_str());
    assert!(s.noise_si().unwrap().is_zero());
    let problem = s.to_problem().unwrap();
    let uncertainty = s.uncertainty_si().unwrap().unwrap();
    let (runs, nonlinear_runs, seed) = (3000, 20, 11);
    let stats = s.inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(runs, seed, nonlinear_runs))).unwrap();
    assert_eq!(
        stats,
        statistics(
            &Inputs::new(problem.clone()).with_uncertainty(uncertainty),
            &MonteCarloPlan::new(runs, seed, nonlinear_runs)
        )
        .unwrap()
    );
    // The old code path: the covariance, its warnings and the Monte Carlo of the constants.
    let mean = uncertainty.mean_for(&problem).unwrap();
    let sensitivity = Sensitivity::compute(&problem).unwrap();
    let cov = covariance(&sensitivity, &mean, &uncertainty);
    assert_eq!(stats.covariance, cov);
    assert_eq!(stats.warnings, linearity_warnings(&cov, &uncertainty));
    let options = MonteCarloOptions { keep: 50, ..MonteCarloOptions::new(runs, seed) };
    assert_eq!(
        stats.monte_carlo.as_ref().unwrap(),
        &monte_carlo(&sensitivity, &mean, &uncertainty, &OutputRows::All, &options).unwrap()
    );
    let end = statistics(
        &Inputs::new(problem.clone()).with_uncertainty(uncertainty).with_noise(NoiseModel::default()),
        &MonteCarloPlan::new(runs, seed, 0).at(OutputRows::Last),
    )
    .unwrap();
    assert_eq!(
        end.monte_carlo.unwrap(),
        monte_carlo(&sensitivity, &mean, &uncertainty, &OutputRows::Last, &options).unwrap()
    );
    // The exact error: each kept sample is run_nonlinear of that sample of the constants.
    let nonlinear = stats.nonlinear.as_ref().unwrap();
    assert_eq!(nonlinear.samples.len(), nonlinear_runs);
    for (k, x) in draw_samples(&mean, &uncertainty, seed, 0, nonlinear_runs).iter().enumerate() {
        let h = x.apply(&problem).unwrap().run_nonlinear().unwrap();
        for (i, row) in nonlinear.samples[k].iter().enumerate() {
            assert_eq!(row[..], h.row(i)[1..=12], "sample {k} row {i}");
        }
    }
}

#[test]
fn the_noise_can_push_three_sigma_of_phi_past_the_linearity_limit() {
    // A gyro bias alone stays small; an angle random walk of 20 deg/sqrt(h) reaches
    // 3 sqrt(3) N sqrt(40 s) = 0.19 rad of |phi| at 3 sigma.
    let quiet = turning("[uncertainty.gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\n");
    let stats = quiet.inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(0, 0, 0))).unwrap();
    assert!(stats.warnings.iter().all(|w| !w.contains("|phi|")), "{:?}", stats.warnings);
    let noisy =
        turning("[uncertainty.gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\nangle_random_walk_deg_rt_h = [20.0, 20.0, 20.0]\n");
    let stats = noisy.inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(0, 0, 0))).unwrap();
    let w: Vec<&String> = stats.warnings.iter().filter(|w| w.contains("|phi|")).collect();
    assert_eq!(w.len(), 1, "{:?}", stats.warnings);
    println!("{}", w[0]);
    assert!(stats.warnings.iter().all(|w| !w.contains("sensor noise")));
}

/// The article's example at step 0.1 s with zero present sensor errors and only the noise
/// `noise` (scaled by `scale`), its problem, uncertainty and noise model.
fn article_noise(scale: f64) -> (sins::Problem, sins::analysis::Uncertainty, NoiseModel) {
    let mut s = sins::article::article_example();
    let u: sins::io::UncertaintySpec =
        toml::from_str(&format!("distribution = \"normal\"\n{}", TACTICAL.replace("[uncertainty.", "["))).unwrap();
    s.uncertainty = Some(u);
    s.step_s = 0.1;
    s.output_every = 10;
    s.accelerometer = sins::io::AccelerometerSpec::default();
    s.gyro = sins::io::GyroSpec::default();
    let mut noise = s.noise_si().unwrap();
    for t in [&mut noise.gyro, &mut noise.accelerometer] {
        for a in 0..3 {
            t.white[a] *= scale;
            t.bias_sigma[a] *= scale;
            t.random_walk[a] *= scale;
        }
    }
    (s.to_problem().unwrap(), s.uncertainty_si().unwrap().unwrap(), noise)
}

#[test]
fn the_exact_error_with_noise_agrees_with_the_covariance_and_the_linear_samples() {
    let runs = 400;
    let options = MonteCarloOptions { keep: runs, ..MonteCarloOptions::new(runs, 2018) };
    // Position, velocity, pitch, phi: the example starts at pitch 89 deg, where dpsi and dgamma
    // are ill-defined (docs/METHOD.md section 5).
    let components = [0, 1, 2, 3, 4, 5, 7, 9, 10, 11];
    let mut largest = Vec::new();
    for scale in [1.0, 2.0] {
        let (problem, uncertainty, noise) = article_noise(scale);
        let mean = uncertainty.mean_for(&problem).unwrap();
        let sensitivity = Sensitivity::compute(&problem).unwrap();
        let nominal = NominalSteps::compute(&problem).unwrap();
        let started = std::time::Instant::now();
        let exact = exact_monte_carlo(&problem, &mean, &uncertainty, &noise, &OutputRows::Last, &options).unwrap();
        let cost = started.elapsed();
        let linear =
            noise_monte_carlo(&sensitivity, &nominal, &mean, &uncertainty, &noise, &OutputRows::Last, &options)
                .unwrap();
        let total =
            total_covariance(&sensitivity, &mean, &uncertainty, &NoiseCovariance::compute(&problem, &noise).unwrap())
                .unwrap();
        let last = sensitivity.last();
        let bound = 3.0 / (2.0 * runs as f64).sqrt();
        let mut ratios = Vec::new();
        for &c in &components {
            let ratio = exact.sigma[0][c] / total.covariance.sigma[last][c];
            ratios.push(format!("{} {ratio:.3}", COMPONENTS[c]));
            assert!((ratio - 1.0).abs() < bound, "x{scale} {}: {ratio} (bound {bound:.3})", COMPONENTS[c]);
        }
        // The same samples through the linear model and the exact error: per sample, the
        // difference relative to the covariance's sigma.
        let mut worst = [0.0_f64; 12];
        for (e, l) in exact.samples.iter().zip(&linear.samples) {
            for &c in &components {
                worst[c] = worst[c].max((e[0][c] - l[0][c]).abs() / total.covariance.sigma[last][c]);
            }
        }
        println!(
            "noise x{scale}: {runs} exact-error samples in {:.2} s; sigma / covariance at the end: {}; \
             largest |exact - linear| per sample / sigma: {}",
            cost.as_secs_f64(),
            ratios.join(", "),
            components.iter().map(|&c| format!("{} {:.2e}", COMPONENTS[c], worst[c])).collect::<Vec<_>>().join(", ")
        );
        let sigma_difference: Vec<String> = components
            .iter()
            .map(|&c| format!("{} {:.1e}", COMPONENTS[c], exact.sigma[0][c] / linear.sigma[0][c] - 1.0))
            .collect();
        println!("noise x{scale}: exact / linear sample sigma - 1, same samples: {}", sigma_difference.join(", "));
        largest.push(worst);
    }
    // Second order: twice the noise, twice the relative difference (four times the absolute).
    for &c in &[0, 1, 2, 3, 4, 5, 9, 10, 11] {
        let growth = largest[1][c] / largest[0][c];
        println!("{}: relative difference grows x{growth:.2} for twice the noise", COMPONENTS[c]);
        assert!((1.6..2.4).contains(&growth), "{}: {growth}", COMPONENTS[c]);
        assert!(largest[0][c] < 0.05, "{}: {}", COMPONENTS[c], largest[0][c]);
    }
}

#[test]
fn the_exact_error_monte_carlo_with_noise_does_not_depend_on_the_threads() {
    let (problem, uncertainty, noise) = article_noise(1.0);
    let mean = uncertainty.mean_for(&problem).unwrap();
    let options = MonteCarloOptions { keep: 3, ..MonteCarloOptions::new(40, 3) };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| exact_monte_carlo(&problem, &mean, &uncertainty, &noise, &OutputRows::All, &options).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(3));
    // Another seed, another noise.
    let other = exact_monte_carlo(
        &problem,
        &mean,
        &uncertainty,
        &noise,
        &OutputRows::All,
        &MonteCarloOptions { seed: 4, ..options },
    )
    .unwrap();
    assert_ne!(one.sigma, other.sigma);
}

#[test]
fn bad_rows_and_runs_are_refused_with_noise_too() {
    let s = turning(&with_constants(TACTICAL));
    let rows = s.to_problem().unwrap().validate().unwrap().output_rows();
    match s.inputs().and_then(|i| {
        statistics_with_parts(&i, &MonteCarloPlan::new(10, 1, 0).at(OutputRows::Indices(vec![0, rows])), None)
    }) {
        Err(sins::SinsError::CountOutOfRange { field, value, .. }) => {
            assert_eq!((field.as_str(), value), ("rows", rows));
        }
        other => panic!("{other:?}"),
    }
    for (runs, nonlinear_runs) in [(1, 0), (0, 1)] {
        match s.inputs().and_then(|i| {
            statistics_with_parts(&i, &MonteCarloPlan::new(runs, 1, nonlinear_runs).at(OutputRows::Last), None)
        }) {
            Err(sins::SinsError::CountOutOfRange { field, value: 1, .. }) => assert_eq!(field, "runs"),
            other => panic!("{other:?}"),
        }
    }
}
