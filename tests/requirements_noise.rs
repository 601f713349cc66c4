//! Requirements with sensor noise (issue 9): a `3sigma` requirement's sigma includes the noise of
//! `[uncertainty.gyro]` / `[uncertainty.accelerometer]`, and the allocation covers the six noise
//! groups (`gyro.angle_random_walk` .. `accelerometer.acceleration_random_walk`). Each test holds
//! the verdict to numbers independent of `requirements.rs`: closed forms, the covariance APIs of
//! `noise_covariance`, a dense run, and the verdicts recorded before the noise (bit for bit).
use sins::requirements::{check_scenario, Requirements, Verdict};
use sins::{article, Scenario};

fn scenario(toml: &str) -> Scenario {
    Scenario::from_toml_str(toml).unwrap_or_else(|e| panic!("{e}\n{toml}"))
}

/// The article's flight with `uncertainty` (TOML of an `[uncertainty]` section, or none).
fn article_with(uncertainty: Option<&str>, output_every: usize) -> Scenario {
    let mut s = article::article_example();
    s.output_every = output_every;
    s.uncertainty = uncertainty.map(|u| toml::from_str(u).unwrap_or_else(|e| panic!("{e}\n{u}")));
    s
}

const CONSTANTS: &str = "distribution = \"normal\"\n[gyro]\nscale = [0.001, 0.001, 0.001]\nbias_deg_h = [1.0, 2.0, 3.0]\n\
     [accelerometer]\nbias_m_s2 = [0.01, 0.01, 0.01]\n";

/// Requirements of every kind: each quantity class, `end`, `max`, a time, both bases.
const MIXED: &str = "[[requirement]]\nquantity = \"position_error_norm\"\nlimit = 500.0\n\
     [[requirement]]\nquantity = \"dy\"\nat = \"max\"\nlimit = 300.0\nbasis = \"3sigma\"\n\
     [[requirement]]\nquantity = \"dtheta\"\nat = 30.0\nlimit = 2.0\nbasis = \"3sigma\"\n\
     [[requirement]]\nquantity = \"velocity_error_norm\"\nat = \"max\"\nlimit = 50.0\nbasis = \"3sigma\"\n\
     [[requirement]]\nquantity = \"attitude_error_norm\"\nlimit = 3.0\nbasis = \"3sigma\"\n\
     [[requirement]]\nquantity = \"phi_z\"\nat = \"max\"\nlimit = 2.0\n";

const VALUE_ONLY: &str = "[[requirement]]\nquantity = \"position_error_norm\"\nlimit = 500.0\n\
     [[requirement]]\nquantity = \"dvy\"\nat = \"max\"\nlimit = 15.0\n\
     [[requirement]]\nquantity = \"dpsi\"\nat = 40.0\nlimit = 0.1\n";

/// The cases whose verdicts were recorded before the noise entered the requirements.
fn baseline_cases() -> Vec<(&'static str, Verdict)> {
    let reqs = |t: &str| Requirements::from_toml_str(t).unwrap();
    vec![
        ("article, constants, mixed", check_scenario(&article_with(Some(CONSTANTS), 10), &reqs(MIXED)).unwrap()),
        ("article, no uncertainty, value", check_scenario(&article_with(None, 10), &reqs(VALUE_ONLY)).unwrap()),
        ("article, constants, value", check_scenario(&article_with(Some(CONSTANTS), 100), &reqs(VALUE_ONLY)).unwrap()),
    ]
}

const BASELINE: &str = "tests/data/requirements_baseline.json";

#[test]
fn a_scenario_without_noise_gives_the_verdict_recorded_before_the_noise_bit_for_bit() {
    let now: Vec<(String, String)> =
        baseline_cases().into_iter().map(|(n, v)| (n.to_owned(), v.to_json_string().unwrap())).collect();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(BASELINE);
    if std::env::var_os("SINS_WRITE_REQUIREMENTS_BASELINE").is_some() {
        std::fs::write(&path, serde_json::to_string_pretty(&now).unwrap()).unwrap();
        return;
    }
    let recorded: Vec<(String, String)> = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(recorded.len(), now.len());
    for ((name, before), (_, after)) in recorded.iter().zip(&now) {
        // serde_json writes the shortest text that reads back to the same f64: equal text is
        // equal bits.
        assert_eq!(before, after, "{name}");
        println!("{name}: identical to the recorded verdict ({} bytes of JSON)", after.len());
    }
}
