//! CPU time of the batch engine per run-step on the article's flight, for `perf stat` on a
//! loaded machine (task-clock counts this process's own CPU time, whatever else runs):
//! `RAYON_NUM_THREADS=1 perf stat -e task-clock target/release/examples/batch_speed linear avx512 2048`.
use sins::batch::{BatchOut, ExactBatch, LinearBatch, SimdPath, SuperposedBatch};
use sins::run::SENSOR_PARAMETERS;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (method, path, rows) = (args[1].as_str(), args[2].as_str(), args[3].parse::<usize>().expect("rows"));
    let path = SimdPath::supported().into_iter().find(|p| p.name() == path).expect("a supported path");
    let base = sins::article::article_example().to_problem().expect("valid");
    let steps = base.validate().expect("valid").steps;
    let p = base.sensor_parameters();
    let params: Vec<f64> = (0..rows).flat_map(|i| p.map(|v| v * (0.5 + (i % 11) as f64 / 10.0)).to_vec()).collect();
    // "linear", "exact": full histories; "linear-final", "exact-final": the final values alone.
    let final_only = method.ends_with("-final");
    let method = method.trim_end_matches("-final");
    let times = match method {
        "linear" => LinearBatch::new(&base, final_only).expect("valid").times(),
        "exact" => ExactBatch::new(&base, final_only).expect("valid").times(),
        _ => 1,
    };
    let n = rows * times * 3;
    let (mut dr, mut dv, mut da, mut phi) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut computed = vec![false; rows];
    let started = std::time::Instant::now();
    let out = BatchOut { dr: &mut dr, dv: &mut dv, dangles: &mut da, phi: &mut phi };
    match method {
        "linear" => LinearBatch::new(&base, final_only).expect("valid").run(path, &params, out, &mut computed, None),
        "exact" => ExactBatch::new(&base, final_only).expect("valid").run(path, &params, out, &mut computed, None),
        _ => SuperposedBatch::new(&base).expect("valid").run(path, &params, out, &mut computed),
    }
    .expect("runs");
    let wall = started.elapsed().as_secs_f64();
    assert!(computed.iter().all(|&c| c) && params.len() == rows * SENSOR_PARAMETERS);
    println!(
        "{method} {} {rows} rows x {steps} steps: {:.3} s wall, {:.2} ns per run-step wall",
        path.name(),
        wall,
        wall / (rows * steps) as f64 * 1e9
    );
}
