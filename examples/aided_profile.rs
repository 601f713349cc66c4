//! Times the aided statistics of a scenario file (for profiling): `cargo run --release --example aided_profile FILE [RUNS]`.
fn main() {
    let path = std::env::args().nth(1).expect("a scenario file");
    let runs: usize = std::env::args().nth(2).map_or(0, |r| r.parse().expect("runs"));
    let inputs = sins::Scenario::from_file(&path).expect("scenario").inputs().expect("inputs");
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let s = sins::analysis::statistics(&inputs, &sins::analysis::MonteCarloPlan::new(runs, 1, 0)).expect("stats");
        println!("{:.3} s, {} rows", t.elapsed().as_secs_f64(), s.covariance.t_s.len());
    }
}
