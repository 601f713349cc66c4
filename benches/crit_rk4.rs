//! The inner loop: one RK4 step of the error model (8) with the nominal navigation equations and a
//! tabulated flight, and a whole 66 s flight of the article's example at h = 1 ms.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sins::model::rk4_step;
use sins::model::{joint_derivative, joint_rk4_step};
use sins::{Flight, FlightTable, Problem};
use std::hint::black_box;

/// The article example's flight sampled every `spacing_s` into a table.
fn tabulated(problem: &Problem, spacing_s: f64) -> Flight {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (problem.duration_s / spacing_s).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * spacing_s).collect();
    let samples: Vec<_> = t.iter().map(|&t| problem.flight.sample(t)).collect();
    let accel: Vec<[f64; 3]> = samples.iter().map(|s| s.accel_m_s2.into()).collect();
    let rate: Vec<[f64; 3]> = samples.iter().map(|s| s.rate_rad_s.into()).collect();
    Flight::Table(FlightTable::new(&t, &accel, &rate).expect("valid table"))
}

fn article_problem(step_s: f64) -> Problem {
    let mut p = sins::article::article_example().to_problem().expect("the embedded example is valid");
    p.step_s = step_s;
    p
}

fn one_step(c: &mut Criterion) {
    let h = 0.001;
    let mut problem = article_problem(h);
    problem.flight = tabulated(&problem, h / 2.0);
    let (sensors, gravity) = (problem.sensor_errors(), problem.gravity);
    let start = (problem.initial_state(), problem.initial_error_state());
    let steps = 60_000; // stay inside the 66 s table
    let mut group = c.benchmark_group("rk4_step");
    group.throughput(Throughput::Elements(1));
    // The fused step (AVX2 where the CPU has it), bit-identical to the generic one below.
    group.bench_function("error_model_8_with_nominal_tabulated", |b| {
        let (mut x, mut cursor, mut k) = (start, 0usize, 0usize);
        b.iter(|| {
            if k == steps {
                (x, cursor, k) = (start, 0, 0);
            }
            let t = k as f64 * h;
            let inputs = problem.flight.step_inputs(&mut cursor, t, h);
            joint_rk4_step(&mut x, h, &inputs, &sensors, &gravity);
            k += 1;
            black_box(&x);
        });
    });
    // `rk4_step` of `joint_derivative`, as `Problem::integrate` runs it.
    group.bench_function("generic_rk4_step_of_joint_derivative", |b| {
        let (mut x, mut cursor, mut k) = (start, 0usize, 0usize);
        b.iter(|| {
            if k == steps {
                (x, cursor, k) = (start, 0, 0);
            }
            let t = k as f64 * h;
            let inputs = problem.flight.step_inputs(&mut cursor, t, h);
            let driven = [sensors.drive(&inputs[0]), sensors.drive(&inputs[1]), sensors.drive(&inputs[2])];
            x = rk4_step(&x, h, &driven, |s, d| joint_derivative(s, d, &gravity));
            k += 1;
            black_box(&x);
        });
    });
    group.finish();
}

fn whole_flight(c: &mut Criterion) {
    let mut group = c.benchmark_group("article_flight_66s_h1ms");
    group.sample_size(20);
    let mut problem = article_problem(0.001);
    problem.output_every = 100;
    group.throughput(Throughput::Elements(66_000));
    group.bench_function("linear_as_given", |b| b.iter(|| black_box(problem.run_linear().expect("runs"))));
    let mut tabulated_problem = problem.clone();
    tabulated_problem.flight = tabulated(&problem, 0.0005);
    group.bench_function("linear_tabulated", |b| b.iter(|| black_box(tabulated_problem.run_linear().expect("runs"))));
    group.bench_function("nonlinear_as_given", |b| b.iter(|| black_box(problem.run_nonlinear().expect("runs"))));
    group.finish();
}

criterion_group!(benches, one_step, whole_flight);
criterion_main!(benches);
