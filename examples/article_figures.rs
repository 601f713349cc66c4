//! Prints the article example's figures beside the article's (a quick look from Rust).
fn main() {
    let problem = sins::Scenario::to_problem(&sins::article::article_example()).expect("valid");
    let history = problem.run_linear().expect("runs");
    for f in sins::article::compare(&history).expect("non-empty") {
        println!("{:<18} article {:>8.3} {:<4} computed {:>9.3}  ratio {:.2}", f.published.name, f.published.value, f.published.unit, f.computed, f.ratio());
    }
    let last = history.len() - 1;
    println!("end: R = {:?}, angles_deg = {:?}", history.r_m[last], history.angles_rad[last] / sins::units::DEG);
}
