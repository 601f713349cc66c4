//! Every bad input of the core gives its own error variant, naming what is wrong; none panics.
mod common;

use nalgebra::{Matrix3, Vector3};
use sins::{BodyInputs, Flight, FlightTable, Gravity, InitialAttitude, Problem, Scenario, SinsError};

fn good() -> Problem {
    Problem::new(common::tumbling_flight(), 2.0, 0.01)
}

/// A named way to spoil a valid problem.
type Spoiler = (&'static str, Box<dyn Fn(&mut Problem)>);

fn field_of(e: &SinsError) -> String {
    match e {
        SinsError::NonFinite { field, .. }
        | SinsError::OutOfRange { field, .. }
        | SinsError::CountOutOfRange { field, .. }
        | SinsError::LengthMismatch { field, .. }
        | SinsError::AtEarthCenter { field, .. }
        | SinsError::NotRotation { field, .. }
        | SinsError::Invalid { field, .. } => field.clone(),
        other => panic!("no field in {other:?}"),
    }
}

#[test]
fn non_finite_and_out_of_range_settings() {
    let cases: Vec<Spoiler> = vec![
        ("step_s", Box::new(|p| p.step_s = f64::NAN)),
        ("duration_s", Box::new(|p| p.duration_s = f64::INFINITY)),
        ("gravity.mu_m3_s2", Box::new(|p| p.gravity.mu_m3_s2 = f64::NAN)),
        ("gravity.earth_center_m[1]", Box::new(|p| p.gravity.earth_center_m.y = f64::NAN)),
        ("initial.position_m[2]", Box::new(|p| p.position_m.z = f64::NAN)),
        ("initial.velocity_m_s[0]", Box::new(|p| p.velocity_m_s.x = f64::NEG_INFINITY)),
        (
            "initial.attitude_deg[1]",
            Box::new(|p| p.attitude = InitialAttitude::Angles(Vector3::new(0.0, f64::NAN, 0.0))),
        ),
        ("initial_errors.position_m[0]", Box::new(|p| p.initial_errors.position_m.x = f64::NAN)),
        ("accelerometer.bias[2]", Box::new(|p| p.accelerometer.bias.z = f64::NAN)),
        ("gyro.nonorthogonality[5]", Box::new(|p| p.gyro.nonorthogonality_rad[5] = f64::INFINITY)),
    ];
    for (field, spoil) in &cases {
        let mut p = good();
        spoil(&mut p);
        let e = p.run_linear().unwrap_err();
        assert!(matches!(e, SinsError::NonFinite { .. }), "{field}: {e:?}");
        assert_eq!(&field_of(&e), field);
        assert!(e.to_string().contains(field), "{e}");
        assert_eq!(p.run_nonlinear().unwrap_err().to_string(), e.to_string(), "the nonlinear run checks the same");
    }
    let cases: Vec<Spoiler> = vec![
        ("step_s", Box::new(|p| p.step_s = 0.0)),
        ("step_s", Box::new(|p| p.step_s = -0.01)),
        ("duration_s", Box::new(|p| p.duration_s = 0.0)),
        ("gravity.mu_m3_s2", Box::new(|p| p.gravity.mu_m3_s2 = -1.0)),
    ];
    for (field, spoil) in &cases {
        let mut p = good();
        spoil(&mut p);
        let e = p.run_linear().unwrap_err();
        assert!(matches!(e, SinsError::OutOfRange { .. }), "{field}: {e:?}");
        assert_eq!(&field_of(&e), field);
    }
    // A count prints as an integer.
    let mut p = good();
    p.output_every = 0;
    let e = p.run_linear().unwrap_err();
    assert!(matches!(e, SinsError::CountOutOfRange { value: 0, .. }), "{e:?}");
    assert_eq!(e.to_string(), "output_every = 0 is invalid: must be >= 1");
}

#[test]
fn grid_against_the_flight() {
    let mut p = good();
    p.step_s = 3.0;
    assert_eq!(p.run_linear().unwrap_err(), SinsError::StepLongerThanFlight { step_s: 3.0, duration_s: 2.0 });

    let table = FlightTable::new(&[0.0, 1.0, 1.5], &[[0.0; 3]; 3], &[[0.0; 3]; 3]).unwrap();
    let mut p = Problem::new(Flight::Table(table), 2.0, 0.01);
    assert_eq!(p.run_linear().unwrap_err(), SinsError::DurationBeyondFlight { duration_s: 2.0, available_s: 1.5 });
    p.duration_s = 1.5;
    assert!(p.run_linear().is_ok(), "the whole table is usable");

    let mut p = good();
    p.duration_s = 1e9;
    p.step_s = 1e-6;
    assert!(matches!(p.run_linear().unwrap_err(), SinsError::OutOfRange { ref field, .. } if field == "step_s"));
    p.step_s = 1e-2;
    match p.run_linear().unwrap_err() {
        SinsError::CountOutOfRange { field, reason, .. } => {
            assert_eq!(field, "output_every");
            assert!(reason.contains("raise output_every"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn positions_at_the_earths_centre_and_matrices_that_are_not_rotations() {
    let mut p = good();
    p.position_m = p.gravity.earth_center_m;
    assert_eq!(field_of(&p.run_linear().unwrap_err()), "initial.position_m");

    let mut p = good();
    p.initial_errors.position_m = p.gravity.earth_center_m;
    assert!(matches!(p.run_nonlinear().unwrap_err(), SinsError::AtEarthCenter { .. }));

    for (dcm, why) in [
        (Matrix3::identity() * 1.01, "scaled"),
        (-Matrix3::identity(), "improper"),
        (Matrix3::new(1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), "sheared"),
    ] {
        let mut p = good();
        p.attitude = InitialAttitude::Dcm(dcm);
        let e = p.run_linear().unwrap_err();
        assert!(matches!(e, SinsError::NotRotation { .. }), "{why}: {e:?}");
        assert_eq!(field_of(&e), "initial.dcm");
    }
    let mut p = good();
    let mut dcm = Matrix3::identity();
    dcm[(1, 2)] = f64::NAN;
    p.attitude = InitialAttitude::Dcm(dcm);
    assert_eq!(field_of(&p.run_linear().unwrap_err()), "initial.dcm[1][2]");
}

#[test]
fn a_run_that_leaves_the_finite_numbers_names_the_time() {
    // A flight whose data turn to NaN after 1 s: the error names the first step end after it.
    let mut p = Problem::new(
        Flight::from_fn(|t| BodyInputs {
            accel_m_s2: Vector3::new(if t > 1.0 { f64::NAN } else { 1.0 }, 0.0, 0.0),
            rate_rad_s: Vector3::zeros(),
        }),
        2.0,
        0.25,
    );
    assert_eq!(p.run_linear().unwrap_err(), SinsError::Diverged { t_s: 1.25 });
    // Overflow: an absurd acceleration that becomes infinite in the state.
    p.flight =
        Flight::from_fn(|_| BodyInputs { accel_m_s2: Vector3::new(1.7e308, 0.0, 0.0), rate_rad_s: Vector3::zeros() });
    p.gravity = Gravity::OFF;
    assert!(matches!(p.run_nonlinear().unwrap_err(), SinsError::Diverged { .. }));
}

#[test]
fn bad_scenario_text() {
    let base = "duration_s = 1.0\nstep_s = 0.1\n[flight]\n[[flight.segment]]\nduration_s = 1.0\n";
    assert!(Scenario::from_toml_str(base).unwrap().to_problem().is_ok());

    let typo = format!("{base}[gyro]\nbias_deg_hr = [1.0, 1.0, 1.0]\n");
    match Scenario::from_toml_str(&typo).unwrap_err() {
        SinsError::Parse { message } => {
            assert!(message.contains("bias_deg_hr"), "{message}");
            assert!(message.contains("line 7"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    let short = base.replace("duration_s = 1.0\nstep", "duration_s = 2.0\nstep");
    assert!(matches!(
        Scenario::from_toml_str(&short).unwrap().to_problem().unwrap_err(),
        SinsError::DurationBeyondFlight { .. }
    ));
    let both =
        format!("{base}[initial]\nattitude_deg = [0.0, 0.0, 0.0]\ndcm = [[1.0,0.0,0.0],[0.0,1.0,0.0],[0.0,0.0,1.0]]\n");
    assert_eq!(field_of(&Scenario::from_toml_str(&both).unwrap().to_problem().unwrap_err()), "initial.attitude_deg");
    let no_flight = "duration_s = 1.0\nstep_s = 0.1\n[flight]\n";
    assert_eq!(field_of(&Scenario::from_toml_str(no_flight).unwrap().to_problem().unwrap_err()), "flight");
    let half_arrays = "duration_s = 1.0\nstep_s = 0.1\n[flight]\nt_s = [0.0, 1.0]\n";
    assert_eq!(field_of(&Scenario::from_toml_str(half_arrays).unwrap().to_problem().unwrap_err()), "flight.accel_m_s2");
    let arrays = "duration_s = 1.0\nstep_s = 0.1\n[flight]\nt_s = [0.0, 1.0]\naccel_m_s2 = [[0.0,0.0,0.0]]\nrate_rad_s = [[0.0,0.0,0.0],[0.0,0.0,0.0]]\n";
    assert!(matches!(
        Scenario::from_toml_str(arrays).unwrap().to_problem().unwrap_err(),
        SinsError::LengthMismatch { expected: 2, found: 1, .. }
    ));
    let json_typo = r#"{"duration_s": 1.0, "step_s": 0.1, "flight": {"segment": [{"duration_s": 1.0}]}, "gravty": {}}"#;
    assert!(
        matches!(Scenario::from_json_str(json_typo).unwrap_err(), SinsError::Parse { message } if message.contains("gravty"))
    );
}

#[test]
fn bad_flight_csv_names_row_and_column() {
    let dir = std::env::temp_dir().join(format!("sins-bad-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let header = "t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s\n";
    let scenario = "duration_s = 1.0\nstep_s = 0.1\n[flight]\ncsv = \"flight.csv\"\n";
    std::fs::write(dir.join("s.toml"), scenario).unwrap();
    let load = |csv: &str| {
        std::fs::write(dir.join("flight.csv"), csv).unwrap();
        Scenario::from_file(dir.join("s.toml")).unwrap().to_problem()
    };
    assert!(
        load(&format!("{header}0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n")).is_ok(),
        "a relative path is taken from the file's folder"
    );
    let cases = [
        (format!("{header}0,0,0,0,0,0,0\n1,0,x,0,0,0,0\n"), 3, "ay_m_s2"),
        (format!("{header}0,0,0,0,0,0,0\n1,0,0,0,0,nan,0\n"), 3, "wy_rad_s"),
        (format!("{header}0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n"), 3, "t_s"),
        ("t,ax,ay,az,wx,wy,wz\n0,0,0,0,0,0,0\n".to_owned(), 1, "header"),
        (format!("{header}0,0,0,0,0,0,0\n1,0,0\n"), 3, "-"),
    ];
    for (csv, row, column) in cases {
        match load(&csv).unwrap_err() {
            SinsError::Csv { row: r, column: c, .. } => assert_eq!((r, c.as_str()), (row, column), "{csv}"),
            other => panic!("{csv}: {other:?}"),
        }
    }
    match load(&format!("{header}0,0,0,0,0,0,0\n")).unwrap_err() {
        SinsError::Csv { path, row: 2, reason, .. } => {
            assert!(path.ends_with("flight.csv") && reason.contains("1 data row(s)"), "{path}: {reason}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        load(&format!("{header}0,0,0,0,0,0,0\n0.5,0,0,0,0,0,0\n")).unwrap_err(),
        SinsError::DurationBeyondFlight { .. }
    ));
    std::fs::remove_file(dir.join("flight.csv")).unwrap();
    assert!(matches!(Scenario::from_file(dir.join("s.toml")).unwrap().to_problem().unwrap_err(), SinsError::Io { .. }));
    assert!(matches!(Scenario::from_file(dir.join("missing.toml")).unwrap_err(), SinsError::Io { .. }));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_step_far_too_large_for_the_rates_is_an_error_not_garbage() {
    // 1e5 rad/s at a 0.05 s step is far beyond RK4's stability: A grows by ~1e13 a step while
    // finite, and the angles read from it are garbage; the run names the time instead.
    let mut p = Problem::new(
        Flight::from_fn(|_| BodyInputs { accel_m_s2: Vector3::zeros(), rate_rad_s: Vector3::new(1e5, 0.0, 0.0) }),
        1.0,
        0.05,
    );
    p.gravity = Gravity::OFF;
    p.gyro.scale.x = 0.01;
    for result in [p.run_linear(), p.run_nonlinear()] {
        assert!(matches!(result, Err(SinsError::StepTooLarge { t_s, .. }) if t_s == 0.05), "{result:?}");
    }
}

#[test]
fn a_run_stops_when_cancelled() {
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let mut p = good();
    p.cancel = Some(flag.clone());
    assert_eq!(p.run_linear().unwrap_err(), SinsError::Cancelled { t_s: 0.0 });
    assert_eq!(p.run_nonlinear().unwrap_err(), SinsError::Cancelled { t_s: 0.0 });
    flag.store(false, std::sync::atomic::Ordering::Relaxed);
    assert!(p.run_linear().is_ok());
}
