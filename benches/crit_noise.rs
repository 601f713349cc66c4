//! The cost of the sensor noise (issue 9) on the article's example with a tactical-grade noise
//! set, each beside one `run_linear` of the same flight measured in the same run:
//! - the noise covariance at every step (target: at most 10 times one run);
//! - the variance budget of the 51 independent sources;
//! - a 10 000-sample Monte Carlo of the final errors with the noise sampled per RK4 step
//!   (target: 2 s on this 2-core machine).
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sins::analysis::NoiseCovariance;
use sins::analysis::{noise_monte_carlo, Inputs, NominalSteps, VarianceBudget};
use sins::analysis::{MonteCarloOptions, OutputRows};
use sins::run::Sensitivity;
use std::hint::black_box;

/// A tactical-grade IMU's datasheet noise on every axis.
const TACTICAL: &str = "distribution = \"normal\"\n\
    [gyro]\nangle_random_walk_deg_rt_h = [0.15, 0.15, 0.15]\nbias_instability_deg_h = [1.0, 1.0, 1.0]\n\
    bias_correlation_s = [100.0, 100.0, 100.0]\nrate_random_walk_deg_h_rt_h = [2.0, 2.0, 2.0]\n\
    [accelerometer]\nvelocity_random_walk_ug_rt_hz = [50.0, 50.0, 50.0]\nbias_instability_ug = [100.0, 100.0, 100.0]\n\
    bias_correlation_s = [300.0, 300.0, 300.0]\nacceleration_random_walk_m_s2_rt_h = [3e-3, 3e-3, 3e-3]\n";

fn article_with_noise() -> sins::Scenario {
    let mut s = sins::article::article_example();
    s.output_every = 1;
    s.uncertainty = Some(toml::from_str(TACTICAL).expect("valid uncertainty"));
    s
}

fn noise(c: &mut Criterion) {
    let s = article_with_noise();
    let problem = s.to_problem().expect("valid");
    let noise = s.noise_si().expect("valid noise");
    let uncertainty = s.uncertainty_si().expect("valid").expect("present");
    let steps = problem.validate().expect("valid").steps as u64;
    let mut group = c.benchmark_group("article_noise");
    group.sample_size(10);
    group.throughput(Throughput::Elements(steps));
    group.bench_function("run_linear", |b| b.iter(|| black_box(problem.run_linear().expect("runs"))));
    group.bench_function("noise_covariance_every_step", |b| {
        b.iter(|| black_box(NoiseCovariance::compute(&problem, &noise).expect("runs")));
    });
    group.bench_function("variance_budget_51_sources", |b| {
        let inputs = Inputs::new(problem.clone()).with_uncertainty(uncertainty).with_noise(noise);
        b.iter(|| black_box(VarianceBudget::compute(&inputs, None).expect("runs")));
    });
    let sensitivity = Sensitivity::compute(&problem).expect("runs");
    let nominal = NominalSteps::compute(&problem).expect("runs");
    let mean = uncertainty.mean_for(&problem).expect("same parametrization");
    let runs = 10_000;
    group.throughput(Throughput::Elements(runs as u64 * steps));
    group.bench_function("monte_carlo_10000_final_errors_per_run_step", |b| {
        b.iter(|| {
            black_box(
                noise_monte_carlo(
                    &sensitivity,
                    &nominal,
                    &mean,
                    &uncertainty,
                    &noise,
                    &OutputRows::Last,
                    &MonteCarloOptions::new(runs, 1),
                )
                .expect("runs"),
            )
        });
    });
    group.finish();
}

/// What bounds the Monte Carlo above: the 18 standard normal draws per sample and step
/// (xoshiro256++ and `rand_distr`'s ziggurat, as `noise_monte_carlo` draws them), alone, per
/// sample-step on one core.
fn draws(c: &mut Criterion) {
    use rand::{RngExt, SeedableRng};
    let mut group = c.benchmark_group("noise_draws");
    group.throughput(Throughput::Elements(1));
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    group.bench_function("eighteen_normals_per_sample_step", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for _ in 0..18 {
                sum += rng.sample::<f64, _>(rand_distr::StandardNormal);
            }
            black_box(sum)
        });
    });
    group.finish();
}

criterion_group!(benches, noise, draws);
criterion_main!(benches);
