//! Prints the article example's figures beside the article's (a quick look from Rust):
//! `cargo run --release --example article_figures`.
fn main() {
    let scenario = sins::article::article_example();
    let problem = scenario.to_problem().expect("the embedded scenario is valid");
    let history = problem.run_linear().expect("the linear model runs");
    for f in sins::article::compare(&history).expect("non-empty history") {
        println!(
            "{:<16} article {:>7.3} {:<3}  computed {:>8.3}  ratio {:.2}",
            f.published.name,
            f.published.value,
            f.published.unit,
            f.computed,
            f.ratio()
        );
    }
    let last = history.len() - 1;
    let (r, angles) = (history.r_m[last], history.angles_rad[last] / sins::units::DEG);
    println!(
        "end: R = ({:.0}, {:.0}, {:.0}) m, yaw/pitch/roll = ({:.2}, {:.2}, {:.2}) deg",
        r.x, r.y, r.z, angles.x, angles.y, angles.z
    );
}
