//! The Monte Carlo sums by unit (issue 12): the statistics computed from the sums of their units,
//! split in any way and merged in unit order, are those of one process bit for bit, for the linear
//! model with and without noise and for the exact error, at every row and at the end.
use sins::analysis::{
    partial_sums, statistics_from_sums, statistics_with_parts, unit_count, MonteCarloPlan, MonteCarloSums, OutputRows,
    Sampling, LINEAR_UNIT_SAMPLES,
};
use sins::Scenario;

const NOISE: &str = "angle_random_walk_deg_rt_h = [0.15, 0.15, 0.15]\nbias_instability_deg_h = [1.0, 1.0, 1.0]\n\
    bias_correlation_s = [100.0, 100.0, 100.0]\n";

/// A 20 s turning flight with random constants (and, with `noise`, gyro noise).
fn scenario(noise: bool) -> Scenario {
    let text = format!(
        "duration_s = 20.0\nstep_s = 0.1\noutput_every = 10\n[initial]\nattitude_deg = [10.0, 60.0, -20.0]\n\
         [gyro]\nbias_deg_h = [2.0, -1.0, 0.5]\n\
         [flight]\n[[flight.segment]]\nduration_s = 20.0\naccel_m_s2 = [20.0, 1.0, -2.0]\nrate_deg_s = [3.0, -2.0, 5.0]\n\
         [uncertainty]\ndistribution = \"normal\"\n[uncertainty.gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\n\
         scale = [1e-3, 1e-3, 1e-3]\n{}[uncertainty.accelerometer]\nbias_m_s2 = [0.01, 0.01, 0.01]\n",
        if noise { NOISE } else { "" }
    );
    Scenario::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The units `0..units` computed in pieces of `split` units, merged in unit order.
fn merged(s: &Scenario, sampling: Sampling, runs: usize, rows: &OutputRows, split: usize) -> MonteCarloSums {
    let inputs = s.inputs().unwrap();
    let units = unit_count(&inputs.noise, sampling, runs);
    let plan = match sampling {
        Sampling::Linear => MonteCarloPlan::new(runs, 7, 0),
        Sampling::Exact => MonteCarloPlan::new(0, 7, runs),
    }
    .at(rows.clone());
    let mut total: Option<MonteCarloSums> = None;
    let mut start = 0;
    while start < units {
        let end = (start + split).min(units);
        let parts = partial_sums(&inputs, sampling, &plan, start..end).unwrap();
        assert_eq!(parts.len(), end - start);
        for part in parts {
            match &mut total {
                None => {
                    let mut zero = MonteCarloSums::zeros(part.first.len(), !part.products.is_empty());
                    zero.merge(part);
                    total = Some(zero);
                }
                Some(t) => t.merge(part),
            }
        }
        start = end;
    }
    total.unwrap()
}

#[test]
fn statistics_from_merged_unit_sums_are_those_of_one_process_bit_for_bit() {
    for noise in [false, true] {
        let s = scenario(noise);
        // More than one linear chunk without noise; several blocks of every kind.
        let (runs, nonlinear_runs) = (if noise { 150 } else { LINEAR_UNIT_SAMPLES + 100 }, 40);
        for rows in [OutputRows::All, OutputRows::Last] {
            let (local, _) = s
                .inputs()
                .and_then(|i| {
                    statistics_with_parts(&i, &MonteCarloPlan::new(runs, 7, nonlinear_runs).at(rows.clone()), None)
                })
                .unwrap();
            for split in [1, 2, 1000] {
                let linear = merged(&s, Sampling::Linear, runs, &rows, split);
                let exact = merged(&s, Sampling::Exact, nonlinear_runs, &rows, split);
                let plan = MonteCarloPlan::new(runs, 7, nonlinear_runs).at(rows.clone());
                let (from_sums, _) =
                    statistics_from_sums(&s.inputs().unwrap(), &plan, Some(&linear), Some(&exact)).unwrap();
                // Equality of f64 is bitwise here (no NaN in these statistics).
                assert_eq!(from_sums, local, "noise {noise}, rows {rows:?}, split {split}");
                assert_eq!(from_sums.monte_carlo.as_ref().unwrap().samples.len(), 50);
                assert_eq!(from_sums.nonlinear.as_ref().unwrap().samples.len(), 40);
            }
        }
    }
}

#[test]
fn unit_ranges_and_sums_of_the_wrong_shape_are_refused_naming_them() {
    let s = scenario(false);
    let inputs = s.inputs().unwrap();
    let units = unit_count(&inputs.noise, Sampling::Exact, 40);
    assert_eq!(units, 3);
    let plan = MonteCarloPlan::new(0, 7, 40).at(OutputRows::Last);
    let e = partial_sums(&inputs, Sampling::Exact, &plan, 2..4).unwrap_err().to_string();
    assert!(e.contains("units"), "{e}");
    let wrong = MonteCarloSums::zeros(2, false);
    let e = statistics_from_sums(&inputs, &plan, None, Some(&wrong)).unwrap_err().to_string();
    assert!(e.contains("nonlinear sums") && e.contains("2 rows"), "{e}");
    let e = statistics_from_sums(&inputs, &plan, None, None).unwrap_err().to_string();
    assert!(e.contains("missing"), "{e}");
}
