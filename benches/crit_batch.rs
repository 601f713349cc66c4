//! The batch engine against the scalar reference it is tested against, on the article's 66 s
//! flight at h = 10 ms (6 600 steps): run-steps per second (one RK4 step of one run), so that
//! criterion's throughput reads directly as ns per run-step. All on every core (rayon), like
//! `sins.run_batch`; each SIMD path this processor supports is measured beside the scalar path.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rayon::prelude::*;
use sins::batch::{BatchOut, ExactBatch, LinearBatch, SimdPath, SuperposedBatch};
use sins::run::SENSOR_PARAMETERS;
use sins::Problem;
use std::hint::black_box;

fn article() -> Problem {
    sins::article::article_example().to_problem().expect("the embedded example is valid")
}

/// `rows` rows of sensor errors around the article's (each entry times a factor in 0.5 .. 1.5).
fn rows(n: usize) -> Vec<f64> {
    let p = article().sensor_parameters();
    (0..n).flat_map(|i| p.map(|v| v * (0.5 + (i % 11) as f64 / 10.0)).to_vec()).collect()
}

fn steps(p: &Problem) -> u64 {
    p.validate().expect("valid").steps as u64
}

/// One scalar run per row, in parallel: what `run_batch` did before the engine.
fn scalar(base: &Problem, params: &[f64], nonlinear: bool) -> usize {
    params
        .par_chunks_exact(SENSOR_PARAMETERS)
        .map(|row| {
            let p = base.with_sensor_parameters(row.try_into().expect("a row")).expect("valid");
            if nonlinear { p.run_nonlinear() } else { p.run_linear() }.expect("runs").len()
        })
        .sum()
}

struct Buffers(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<bool>);

impl Buffers {
    fn new(rows: usize, times: usize) -> Self {
        let n = rows * times * 3;
        Self(vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![false; rows])
    }
    fn out(&mut self) -> (BatchOut<'_>, &mut [bool]) {
        (BatchOut { dr: &mut self.0, dv: &mut self.1, dangles: &mut self.2, phi: &mut self.3 }, &mut self.4)
    }
}

/// One scalar run per row beside the lanes of an integrating kernel on every path: `run` is one
/// batch (`times` output rows per row), `nonlinear` the scalar run to compare with.
fn integrated(
    c: &mut Criterion,
    name: &str,
    nonlinear: bool,
    times: usize,
    run: impl Fn(SimdPath, &[f64], BatchOut<'_>, &mut [bool]),
) {
    let base = article();
    let steps = steps(&base);
    let mut group = c.benchmark_group(name);
    group.sample_size(10);
    let n_scalar = 64;
    group.throughput(Throughput::Elements(n_scalar as u64 * steps));
    let params = rows(n_scalar);
    let scalar_name = if nonlinear { "scalar_run_nonlinear_per_row" } else { "scalar_run_linear_per_row" };
    group.bench_function(scalar_name, |b| b.iter(|| black_box(scalar(&base, &params, nonlinear))));
    let n = 2048;
    let params = rows(n);
    let mut buffers = Buffers::new(n, times);
    group.throughput(Throughput::Elements(n as u64 * steps));
    for path in SimdPath::supported() {
        group.bench_function(BenchmarkId::new("lanes", path.name()), |b| {
            b.iter(|| {
                let (out, computed) = buffers.out();
                run(path, &params, out, computed);
            });
        });
    }
    group.finish();
}

fn linear(c: &mut Criterion) {
    let batch = LinearBatch::new(&article(), false).expect("valid");
    integrated(c, "batch_linear_full_histories", false, batch.times(), |path, params, out, computed| {
        batch.run(path, params, out, computed, None).expect("runs");
    });
}

fn final_values(c: &mut Criterion) {
    let base = article();
    let steps = steps(&base);
    let mut group = c.benchmark_group("batch_linear_final_values");
    group.sample_size(10);
    let n = 100_000;
    let params = rows(n);
    group.throughput(Throughput::Elements(n as u64 * steps));
    let batch = SuperposedBatch::new(&base).expect("valid");
    let mut buffers = Buffers::new(n, 1);
    for path in SimdPath::supported() {
        group.bench_function(BenchmarkId::new("sensitivities", path.name()), |b| {
            b.iter(|| {
                let (out, computed) = buffers.out();
                batch.run(path, &params, out, computed).expect("runs");
            });
        });
    }
    group.finish();
}

fn exact(c: &mut Criterion) {
    let batch = ExactBatch::new(&article(), false).expect("valid");
    integrated(c, "batch_exact_full_histories", true, batch.times(), |path, params, out, computed| {
        batch.run(path, params, out, computed, None).expect("runs");
    });
}

criterion_group!(benches, linear, final_values, exact);
criterion_main!(benches);
