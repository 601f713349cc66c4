//! The corners where the first release gave a wrong or misleading number without a word (issue 8):
//! each test replays the reported case and holds the result to something independent of the code
//! path that was wrong (a dense run, the DCM of eq. (2) built here, a convergence order).
use nalgebra::Vector3;
use sins::analysis::{check, statistics, Inputs, MonteCarloPlan, Requirements};
use sins::analysis::{monte_carlo, nonlinear_monte_carlo, Distribution, MonteCarloOptions, OutputRows, Uncertainty};
use sins::model::dcm_from_angles;
use sins::units::DEG;
use sins::{article, ErrorHistory, Problem, Scenario, SinsError};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

fn scenario(toml: &str) -> Scenario {
    Scenario::from_toml_str(toml).unwrap_or_else(|e| panic!("{e}\n{toml}"))
}

/// The largest |value| of each error column over the rows of a history, and the row's time.
fn row_maxima(h: &ErrorHistory) -> [(f64, f64); 12] {
    let mut out = [(0.0, 0.0); 12];
    for i in 0..h.len() {
        for (k, o) in out.iter_mut().enumerate() {
            let v = h.row(i)[1 + k].abs();
            if v > o.0 {
                *o = (v, h.t_s[i]);
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// 1. Maxima are over every RK4 step, whatever output_every keeps.

#[test]
fn maxima_do_not_depend_on_output_every() {
    let mut dense = article::article_example();
    dense.output_every = 1;
    let dense_run = dense.to_problem().unwrap().run_linear().unwrap();
    let reference = row_maxima(&dense_run);
    for output_every in [1, 10, 100_000, 1_000_000_000] {
        let mut s = article::article_example();
        s.output_every = output_every;
        let run = s.to_problem().unwrap().run_linear().unwrap();
        for (k, (value, t_s)) in reference.iter().enumerate() {
            assert_eq!(run.max_abs[k], *value, "column {k} with output_every = {output_every}");
            assert_eq!(run.max_abs_t_s[k], *t_s, "time of column {k} with output_every = {output_every}");
        }
        let figures = article::compare(&run).unwrap();
        assert_eq!(figures[0].computed, reference[3].0, "max |dVx|");
        assert_eq!(figures[1].computed, reference[0].0, "max |dx|");
        let nonlinear = s.to_problem().unwrap().run_nonlinear().unwrap();
        let exact = row_maxima(&dense.to_problem().unwrap().run_nonlinear().unwrap());
        assert_eq!(nonlinear.max_abs[1], exact[1].0, "nonlinear max |dy|");
    }
    // The reported figures: max |dy| 81.67 m and max |dVx| 15.17 m/s, not 24.78 m and 12.81 m/s.
    assert!((reference[1].0 - 81.67).abs() < 0.05, "{}", reference[1].0);
    assert!((reference[3].0 - 15.17).abs() < 0.05, "{}", reference[3].0);
}

#[test]
fn requirements_at_max_see_every_step_on_both_bases() {
    let with_uncertainty = |output_every: usize| {
        let mut s = article::article_example();
        s.output_every = output_every;
        s.uncertainty = Some(
            toml::from_str(
                "distribution = \"normal\"\n[gyro]\nscale = [0.001, 0.001, 0.001]\n[accelerometer]\nbias_m_s2 = [0.01, 0.01, 0.01]\n",
            )
            .unwrap(),
        );
        s
    };
    let requirements = Requirements::from_toml_str(
        "[[requirement]]\nquantity = \"dy\"\nat = \"max\"\nlimit = 100.0\n\
         [[requirement]]\nquantity = \"dy\"\nat = \"max\"\nlimit = 100.0\nbasis = \"3sigma\"\n",
    )
    .unwrap();
    let verdict = |s: &Scenario| {
        let u = s.uncertainty_si().unwrap();
        check(&Inputs { uncertainty: u.as_ref().copied(), ..Inputs::new(s.to_problem().unwrap()) }, &requirements)
            .unwrap()
    };
    let dense = verdict(&with_uncertainty(1));
    let reference = row_maxima(&with_uncertainty(1).to_problem().unwrap().run_linear().unwrap())[1];
    assert!((dense.results[0].achieved - reference.0).abs() <= 1e-9 * reference.0);
    for output_every in [10, 100_000, 1_000_000_000] {
        let thinned = verdict(&with_uncertainty(output_every));
        for (a, b) in thinned.results.iter().zip(&dense.results) {
            assert!((a.achieved - b.achieved).abs() <= 1e-12 * b.achieved, "{} vs {}", a.achieved, b.achieved);
            assert_eq!(a.t_s, b.t_s);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 2. An initial angle error applies to the angles the user gave, also past pitch 90 deg.

#[test]
fn an_angle_error_past_pitch_90_has_the_users_sign() {
    let s = scenario(
        "duration_s = 0.01\nstep_s = 0.01\n[[flight.segment]]\nduration_s = 0.01\n\
         [initial]\nattitude_deg = [0.0, 100.0, 0.0]\n[initial_errors]\nattitude_deg = [0.0, 0.1, 0.0]\n",
    );
    let p = s.to_problem().unwrap();
    // dA0 = A(0, 100.1, 0) - A(0, 100, 0), built here from eq. (2): a rotation of +0.1 deg about Z.
    let a = dcm_from_angles(&Vector3::new(0.0, 100.0 * DEG, 0.0));
    let da = dcm_from_angles(&Vector3::new(0.0, 100.1 * DEG, 0.0)) - a;
    let phi_z = 0.5 * (da * a.transpose() - a * da.transpose())[(1, 0)];
    // (R_Z(d) - I) has the antisymmetric part sin(d) about Z: +0.1 deg to first order.
    assert!((phi_z - (0.1 * DEG).sin()).abs() < 1e-15, "{}", phi_z / DEG);
    let run = p.run_linear().unwrap();
    assert!((run.phi_rad[0].z - phi_z).abs() < 1e-15, "phi_z(0) = {} deg", run.phi_rad[0].z / DEG);
    // The sensitivities (budget, statistics) take the same dA0.
    let s_run = sins::Sensitivity::compute(&p).unwrap().history_of(&sins::ArticleParameters::from_problem(&p));
    assert!((s_run.phi_rad[0].z - phi_z).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------------
// 3. A pass near pitch +-90 deg mid-flight is warned of, with its time span.

#[test]
fn a_pass_through_pitch_90_mid_flight_is_warned_with_its_span() {
    let s = scenario(
        "duration_s = 40.0\nstep_s = 0.01\noutput_every = 100\n[initial]\nattitude_deg = [0.0, 70.0, 0.0]\n\
         [[flight.segment]]\nduration_s = 40.0\nrate_deg_s = [0.0, 0.0, 1.0]\n[gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\n",
    );
    let p = s.to_problem().unwrap();
    assert!(p.warnings().is_empty(), "the start is 20 deg from the singularity");
    for run in [p.run_linear().unwrap(), p.run_nonlinear().unwrap()] {
        let spans: Vec<&String> = run.warnings.iter().filter(|w| w.contains("within 1 deg of +-90")).collect();
        assert_eq!(spans.len(), 1, "{:?}", run.warnings);
        // Pitch = 70 + t deg: within 1 deg of 90 from t = 19 s to 21 s.
        assert!(spans[0].contains("from t = 19.0") && spans[0].contains("to 20.99"), "{}", spans[0]);
    }
}

// ---------------------------------------------------------------------------------------------
// 4. A segment boundary inside a step: the step ends on it, and RK4 keeps its order 4.

fn two_segments(boundary_s: f64, step_s: f64) -> Problem {
    let s = scenario(&format!(
        "duration_s = 10.0\nstep_s = {step_s:?}\n\
         [[flight.segment]]\nduration_s = {boundary_s:?}\naccel_m_s2 = [40.0, 0.0, 0.0]\n\
         [[flight.segment]]\nduration_s = {:?}\naccel_m_s2 = [12.0, 0.0, 0.0]\nrate_deg_s = [0.0, 0.0, 10.0]\n\
         [accelerometer]\nbias_m_s2 = [0.01, 0.0, 0.0]\n[gyro]\nscale = [0.0, 0.0, 0.01]\n",
        10.0 - boundary_s
    ));
    s.to_problem().unwrap()
}

/// `(dx, nominal x)` at the end.
fn final_x(p: &Problem) -> (f64, f64) {
    let h = p.run_linear().unwrap();
    (h.dr_m[h.len() - 1].x, h.r_m[h.len() - 1].x)
}

#[test]
fn rk4_is_fourth_order_on_an_off_grid_two_segment_flight() {
    // 4.0037 s is off every grid below (h = 0.2 .. 0.025 s); a step across it would be first order
    // (error ratio 2). Finer steps reach the rounding of x (1477 m) before the ratio is clean.
    let values: Vec<(f64, f64)> = [0.2, 0.1, 0.05, 0.025].iter().map(|&h| final_x(&two_segments(4.0037, h))).collect();
    for (name, pick) in [("dx", 0), ("x", 1)] {
        let v: Vec<f64> = values.iter().map(|p| if pick == 0 { p.0 } else { p.1 }).collect();
        for i in 0..2 {
            let ratio = (v[i] - v[i + 1]) / (v[i + 1] - v[i + 2]);
            assert!((ratio - 16.0).abs() < 1.0, "{name}: error ratio {ratio} for h -> h/2 (order 4 gives 16)");
        }
    }
}

#[test]
fn the_reported_off_grid_boundary_matches_a_converged_reference() {
    // The reported case: 4.005 s + 5.995 s at h = 0.01 s was 0.7 % off in dx and 0.6 m in x.
    let (dx, x) = final_x(&two_segments(4.005, 0.01));
    let (dx_ref, x_ref) = final_x(&two_segments(4.005, 0.01 / 16.0));
    assert!((dx - dx_ref).abs() < 1e-8 * dx_ref.abs(), "dx {dx} vs {dx_ref}");
    assert!((x - x_ref).abs() < 1e-6, "x {x} vs {x_ref}");
}

// ---------------------------------------------------------------------------------------------
// 5. Statistics are finite or refused naming the source; the linear model's limits are warned.

fn turning_problem() -> Problem {
    scenario(
        "duration_s = 10.0\nstep_s = 0.01\n[[flight.segment]]\nduration_s = 10.0\naccel_m_s2 = [20.0, 0.0, 0.0]\n\
         rate_deg_s = [0.0, 0.0, 5.0]\n",
    )
    .to_problem()
    .unwrap()
}

#[test]
fn a_spread_that_overflows_the_covariance_is_refused_naming_it() {
    let p = turning_problem();
    let mut spread_si = [0.0; 33];
    spread_si[17] = 1e200; // gyro.scale.z
    let u = Uncertainty { distribution: Distribution::Normal, spread_si, attitude: None };
    match statistics(&Inputs::new(p.clone()).with_uncertainty(u), &MonteCarloPlan::new(100, 1, 0)) {
        Err(SinsError::Invalid { field, reason }) => {
            assert!(field.contains("gyro.scale.z"), "{field}: {reason}");
            assert!(reason.contains("overflow"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn errors_beyond_the_linear_model_are_warned() {
    let mut p = turning_problem();
    p.gyro.scale.z = 0.5;
    let run = p.run_linear().unwrap();
    assert!(run.warnings.iter().any(|w| w.contains("gyro's scale")), "{:?}", run.warnings);
    assert!(run.warnings.iter().any(|w| w.contains("attitude error |phi| reaches")), "{:?}", run.warnings);
    let mut quiet = turning_problem();
    quiet.gyro.scale.z = 1e-3;
    assert!(quiet.run_linear().unwrap().warnings.is_empty());

    let mut spread_si = [0.0; 33];
    spread_si[30] = 100.0 * DEG; // initial attitude, 1-sigma 100 deg
    let u = Uncertainty {
        distribution: Distribution::Normal,
        spread_si,
        attitude: Some(sins::run::AttitudeParametrization::Angles),
    };
    let stats = statistics(&Inputs::new(turning_problem()).with_uncertainty(u), &MonteCarloPlan::new(0, 1, 0)).unwrap();
    assert!(stats.warnings.iter().any(|w| w.contains("3 sigma of the attitude error")), "{:?}", stats.warnings);
    spread_si[30] = 0.01 * DEG;
    let u = Uncertainty { spread_si, ..u };
    assert!(statistics(&Inputs::new(turning_problem()).with_uncertainty(u), &MonteCarloPlan::new(0, 1, 0))
        .unwrap()
        .warnings
        .is_empty());
}

// ---------------------------------------------------------------------------------------------
// 6. A nominal through or near the Earth's centre is refused, naming the time.

#[test]
fn a_nominal_near_the_earths_centre_is_refused_with_the_time() {
    // The reported case: 100 m from the centre at the start.
    let s = scenario(
        "duration_s = 10.0\nstep_s = 0.01\n[gravity]\nearth_center_m = [0.0, -100.0, 0.0]\n\
         [initial]\nvelocity_m_s = [0.0, -20.0, 0.0]\n[[flight.segment]]\nduration_s = 10.0\n",
    );
    match s.to_problem() {
        Err(SinsError::AtEarthCenter { t_s, distance_m, .. }) => assert_eq!((t_s, distance_m), (0.0, 100.0)),
        other => panic!("{other:?}"),
    }
    // A fall from 700 km (above the 631 km radius, where gravity is 813 m/s^2) at 3 km/s crosses
    // it after about 10 s.
    let s = scenario(
        "duration_s = 60.0\nstep_s = 0.01\n[gravity]\nearth_center_m = [0.0, -700000.0, 0.0]\n\
         [initial]\nvelocity_m_s = [0.0, -3000.0, 0.0]\n[[flight.segment]]\nduration_s = 60.0\n",
    );
    let limit_m = (sins::model::MU_EARTH_M3_S2 / sins::model::MAX_GRAVITY_M_S2).sqrt();
    for result in
        [s.to_problem().unwrap().run_linear().map(|_| ()), s.to_problem().unwrap().run_nonlinear().map(|_| ())]
    {
        match result {
            Err(SinsError::AtEarthCenter { t_s, distance_m, limit_m: l, .. }) => {
                assert!(t_s > 5.0 && t_s < 23.0, "t = {t_s}");
                assert!(distance_m < limit_m && distance_m > limit_m - 4000.0, "{distance_m}");
                assert_eq!(l, limit_m);
            }
            other => panic!("{other:?}"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 22. The statistics' Monte Carlo watches the cancel flag.

#[test]
fn a_cancelled_monte_carlo_stops_with_its_error() {
    let p = turning_problem();
    let mut spread_si = [0.0; 33];
    spread_si[0] = 0.01;
    let u = Uncertainty { distribution: Distribution::Normal, spread_si, attitude: None };
    let mean = u.mean_for(&p).unwrap();
    let sensitivity = sins::Sensitivity::compute(&p).unwrap();
    let cancel = AtomicBool::new(true);
    let options = MonteCarloOptions { cancel: Some(&cancel), ..MonteCarloOptions::new(100_000, 1) };
    for result in [
        monte_carlo(&sensitivity, &mean, &u, &OutputRows::All, &options),
        nonlinear_monte_carlo(&p, &mean, &u, &options),
    ] {
        match result {
            Err(SinsError::MonteCarloCancelled { done, runs }) => assert_eq!((done, runs), (0, 100_000)),
            other => panic!("{other:?}"),
        }
    }
    // Through the problem's own flag, as the wheel sets it: the first stage that looks stops.
    let mut flagged = turning_problem();
    flagged.cancel = Some(Arc::new(AtomicBool::new(true)));
    assert!(matches!(
        statistics(&Inputs::new(flagged.clone()).with_uncertainty(u), &MonteCarloPlan::new(100_000, 1, 0)),
        Err(SinsError::Cancelled { .. } | SinsError::MonteCarloCancelled { .. })
    ));
}
