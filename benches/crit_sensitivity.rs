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

/// The cost of the statistics on the ground (issue 19: at most 20 % more): the launch example with
/// the article's sensor table as its uncertainty, with its site and with the same problem's site
/// removed (the Earth-fixed map, CEP and the Monte Carlo's products are all that differs).
fn earth_statistics_cost(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/python/examples/launch.toml"))
        .expect("the launch example");
    let uncertainty = "[uncertainty]\ndistribution = \"normal\"\n\
        [uncertainty.accelerometer]\nbias_m_s2 = [1e-3, 1e-3, 1e-3]\nscale = [1e-4, 1e-4, 1e-4]\n\
        [uncertainty.gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\nscale = [1e-4, 1e-4, 1e-4]\n";
    let scenario = sins::Scenario::from_toml_str(&format!("{text}\n{uncertainty}")).expect("valid");
    let with_site = scenario.inputs().expect("valid");
    let mut without_site = with_site.clone();
    without_site.problem.launch = None;
    for runs in [0, 2000] {
        let plan = sins::analysis::MonteCarloPlan::new(runs, 1, 0);
        let time = |inputs: &sins::analysis::Inputs| {
            mean_time(Duration::from_secs(3), || {
                black_box(sins::analysis::statistics(inputs, &plan).expect("runs"));
            })
        };
        let (site, none) = (time(&with_site), time(&without_site));
        println!(
            "launch example statistics, {runs} Monte Carlo runs: with the Earth-fixed part {site:?}, without \
             {none:?}: ratio {:.3} (target <= 1.2)",
            site.as_secs_f64() / none.as_secs_f64()
        );
    }
    let plan = sins::analysis::MonteCarloPlan::new(0, 1, 0);
    let mut group = c.benchmark_group("launch_statistics");
    group.bench_function("with_site", |b| b.iter(|| black_box(sins::analysis::statistics(&with_site, &plan))));
    group.bench_function("without_site", |b| b.iter(|| black_box(sins::analysis::statistics(&without_site, &plan))));
    group.finish();
}

criterion_group!(benches, sensitivities, monte_carlo_final, earth_statistics_cost);
criterion_main!(benches);
