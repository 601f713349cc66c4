//! The cost of the sensitivities and of the Monte Carlo built on them, on the article's example:
//! - all 39 sensitivities `S(t)` against one `run_linear` (target: at most 40 times);
//! - a Monte Carlo of 1 000 000 samples of the final errors through `S_final` (target: < 10 s);
//! - the nonlinear Monte Carlo, per run-step (a run-step is one RK4 step of one sample).
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sins::analysis::{monte_carlo, nonlinear_monte_carlo, MonteCarloOptions, OutputRows, Uncertainty};
use sins::io::UncertaintySpec;
use sins::run::Sensitivity;
use sins::Problem;
use std::hint::black_box;
use std::time::{Duration, Instant};

fn article() -> Problem {
    sins::article::article_example().to_problem().expect("the embedded example is valid")
}

/// The article's sensor table as 1-sigma, around the example's present values.
fn article_uncertainty() -> Uncertainty {
    let spec: UncertaintySpec = toml::from_str(
        "distribution = \"normal\"\n\
         [accelerometer]\nbias_m_s2 = [0.01, 0.01, 0.01]\nscale = [0.01, 0.01, 0.01]\nnonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n\
         [gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\nscale = [0.01, 0.01, 0.01]\nnonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n",
    )
    .expect("valid uncertainty");
    spec.to_uncertainty().expect("valid uncertainty")
}

/// Mean wall time of `f` over at least `min` of running.
fn mean_time(min: Duration, mut f: impl FnMut()) -> Duration {
    let start = Instant::now();
    let mut n = 0u32;
    while start.elapsed() < min || n < 3 {
        f();
        n += 1;
    }
    start.elapsed() / n
}

fn sensitivities(c: &mut Criterion) {
    let problem = article();
    let steps = problem.validate().expect("valid").steps;
    let linear = mean_time(Duration::from_secs(2), || {
        black_box(problem.run_linear().expect("runs"));
    });
    let all = mean_time(Duration::from_secs(2), || {
        black_box(Sensitivity::compute(&problem).expect("runs"));
    });
    println!(
        "article example, {steps} steps: run_linear {linear:?}, all 39 sensitivities {all:?}: ratio {:.1} (target <= 40)",
        all.as_secs_f64() / linear.as_secs_f64()
    );
    let mut group = c.benchmark_group("article_sensitivities");
    group.throughput(Throughput::Elements(steps as u64));
    group.bench_function("run_linear", |b| b.iter(|| black_box(problem.run_linear().expect("runs"))));
    group.bench_function("sensitivity_all_39", |b| b.iter(|| black_box(Sensitivity::compute(&problem).expect("runs"))));
    group.finish();
}

fn monte_carlo_final(c: &mut Criterion) {
    let problem = article();
    let sensitivity = Sensitivity::compute(&problem).expect("runs");
    let uncertainty = article_uncertainty();
    let mean = uncertainty.mean_for(&problem).expect("same parametrization");
    let runs = 1_000_000;
    let mut group = c.benchmark_group("article_monte_carlo_final_errors");
    group.sample_size(10);
    group.throughput(Throughput::Elements(runs as u64));
    group.bench_function("linear_1e6_samples", |b| {
        b.iter(|| {
            black_box(
                monte_carlo(&sensitivity, &mean, &uncertainty, &OutputRows::Last, &MonteCarloOptions::new(runs, 1))
                    .expect("runs"),
            )
        });
    });
    let nonlinear_runs = 200;
    let steps = problem.validate().expect("valid").steps;
    group.throughput(Throughput::Elements((nonlinear_runs * steps) as u64));
    group.bench_function("nonlinear_200_runs_per_run_step", |b| {
        b.iter(|| {
            black_box(
                nonlinear_monte_carlo(&problem, &mean, &uncertainty, &MonteCarloOptions::new(nonlinear_runs, 1))
                    .expect("runs"),
            )
        });
    });
    group.finish();
}

criterion_group!(benches, sensitivities, monte_carlo_final);
criterion_main!(benches);
