//! Runs the article example's 66 s at h = 1 ms once, without output: a fixed workload for counting
//! the instructions of the inner loop (`valgrind --tool=callgrind`), which, unlike a timing, does
//! not depend on what else the machine is doing.
fn main() {
    let mut problem = sins::article::article_example().to_problem().expect("valid");
    problem.step_s = 0.001;
    let method = std::env::args().nth(1).unwrap_or_default();
    if method == "nonlinear" {
        problem.output_every = 66_000;
        std::hint::black_box(problem.run_nonlinear().expect("runs"));
    } else {
        std::hint::black_box(problem.final_linear_state().expect("runs"));
    }
}
