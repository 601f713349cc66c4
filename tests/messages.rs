//! Error messages in user words (issue 8): numbers in a short form, integers as integers, file
//! lines as an editor shows them, no serde internals, absurd sizes refused up front naming the key;
//! and the file formats that go with them (`at` in seconds, `rate_deg_s` inline, phi columns,
//! `binding` names).
use sins::analysis::budget;
use sins::analysis::{check, statistics, At, MonteCarloPlan, Requirements};
use sins::error::short;
use sins::{FlightTable, Problem, Scenario, SinsError};
use std::path::{Path, PathBuf};

const BASE: &str = "duration_s = 1.0\nstep_s = 0.1\n[flight]\n[[flight.segment]]\nduration_s = 1.0\n";

fn message(e: &SinsError) -> String {
    e.to_string()
}

/// A fresh folder for one test's files.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sins-messages-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

// --- item 13: numbers in messages ----------------------------------------------------------------

#[test]
fn the_short_form_rounds_to_12_digits_and_drops_the_sign_of_zero() {
    assert_eq!(short(0.1 + 0.2), "0.3");
    assert_eq!(short(0.099_999_999_999_999_99), "0.1");
    assert_eq!(short(-0.0), "0.0");
    assert_eq!(short(5.0), "5.0");
    assert_eq!(short(1e-300), "1e-300");
    assert_eq!(short(1.234_567_890_123_456_7e20), "1.23456789012e20");
    assert_eq!(short(f64::MAX), "1.79769313486e308");
    assert_eq!(short(f64::NAN), "NaN");
    assert_eq!(short(f64::NEG_INFINITY), "-inf");
}

#[test]
fn every_variant_that_prints_a_time_or_value_uses_the_short_form() {
    let t = 0.1 + 0.2;
    for e in [
        SinsError::Diverged { t_s: t },
        SinsError::Cancelled { t_s: t },
        SinsError::StepTooLarge { t_s: t, orthogonality_error: 0.5 },
        SinsError::TimeNotIncreasing { row: 2, t_s: t, previous_s: t },
        SinsError::StepLongerThanFlight { step_s: t, duration_s: t },
        SinsError::DurationBeyondFlight { duration_s: t, available_s: t },
        SinsError::OutOfRange { field: "x".into(), value: t, reason: "r".into() },
        SinsError::AtEarthCenter { field: "x".into(), t_s: t, distance_m: t, limit_m: t },
    ] {
        let m = message(&e);
        assert!(m.contains("0.3") && !m.contains("0.30000000000000004"), "{m}");
    }
    let m = message(&SinsError::Cancelled { t_s: -0.0 });
    assert!(m.contains("t = 0.0 s") && !m.contains("-0"), "{m}");
}

#[test]
fn counts_print_as_integers() {
    let mut p = Problem::new(Scenario::from_toml_str(BASE).unwrap().to_problem().unwrap().flight, 1.0, 0.1);
    p.output_every = 0;
    let m = message(&p.validate().unwrap_err());
    assert!(m.contains("output_every = 0 is invalid"), "{m}");
    let text = format!(
        "{BASE}[uncertainty]\ndistribution = \"normal\"\n[uncertainty.accelerometer]\nbias_m_s2 = [0.1, 0.0, 0.0]\n"
    );
    let s = Scenario::from_toml_str(&text).unwrap();
    let m = message(&s.inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(1, 0, 0))).unwrap_err());
    assert!(m.contains("runs = 1 is invalid"), "{m}");
}

#[test]
fn a_missing_relative_csv_names_the_path_as_written_and_resolved() {
    let dir = folder("missing-csv");
    std::fs::write(dir.join("s.toml"), "duration_s = 1.0\nstep_s = 0.1\n[flight]\ncsv = \"data/nowhere.csv\"\n")
        .unwrap();
    let e = Scenario::from_file(dir.join("s.toml")).unwrap().to_problem().unwrap_err();
    let m = message(&e);
    assert!(matches!(e, SinsError::Io { .. }), "{e:?}");
    assert!(m.contains("\"data/nowhere.csv\""), "as written: {m}");
    assert!(m.contains(&dir.join("data/nowhere.csv").display().to_string()), "resolved: {m}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_header_only_csv_names_the_file() {
    let dir = folder("header-only");
    std::fs::write(dir.join("f.csv"), "t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s\n").unwrap();
    let m = message(&sins::io::read_flight_csv(&dir.join("f.csv")).unwrap_err());
    assert!(m.contains("f.csv") && m.contains("at least 2"), "{m}");
    std::fs::remove_dir_all(&dir).unwrap();
}

// --- item 12: one rule for row numbers ------------------------------------------------------------

const HEADER: &str = "t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s\n";

/// `(line, column)` of the CSV error for `text`, and its message.
fn csv_error(dir: &Path, text: &str) -> (usize, String, String) {
    std::fs::write(dir.join("f.csv"), text).unwrap();
    match sins::io::read_flight_csv(&dir.join("f.csv")).unwrap_err() {
        e @ SinsError::Csv { .. } => {
            let SinsError::Csv { row, ref column, .. } = e else { unreachable!() };
            (row, column.clone(), message(&e))
        }
        other => panic!("{text}: {other:?}"),
    }
}

#[test]
fn csv_errors_name_the_files_line_as_an_editor_shows_it() {
    let dir = folder("csv-lines");
    let cases = [
        // Blank and comment lines count: the bad cell is on line 5.
        (format!("{HEADER}0,0,0,0,0,0,0\n\n# a comment\n1,0,x,0,0,0,0\n"), 5, "ay_m_s2"),
        (format!("{HEADER}\n\n0,0,0,0,0,0,0\n1,0,0,0,0,nan,0\n"), 5, "wy_rad_s"),
        (format!("{HEADER}0,0,0,0,0,0,0\r\n\r\n0,0,0,0,0,0,0\r\n"), 4, "t_s"),
        (format!("{HEADER}0,0,0,0,0,0,0\n\n1,0,0\n"), 4, "-"),
        ("t,ax,ay,az,wx,wy,wz\n0,0,0,0,0,0,0\n".to_owned(), 1, "header"),
        (format!("# comment first\n\n{HEADER}0,0,0,0,0,0,0\n1,0,x,0,0,0,0\n"), 5, "ay_m_s2"),
        // Old Mac line ends (a bare CR) are line ends too.
        (format!("{HEADER}0,0,0,0,0,0,0\r\r1,0,x,0,0,0,0\r").replace('\n', "\r"), 4, "ay_m_s2"),
    ];
    for (text, line, column) in cases {
        let (l, c, m) = csv_error(&dir, &text);
        assert_eq!((l, c.as_str()), (line, column), "{text:?}: {m}");
        assert!(m.contains(&format!("line {line}")) && !m.contains("row"), "{m}");
        assert!(!m.contains("record") && !m.contains("byte"), "no csv crate positions: {m}");
    }
    // Samples too close for their change: the two file lines, not 0-based indices.
    let (l, _, m) = csv_error(&dir, &format!("{HEADER}0,0,0,0,0,0,0\n\n1e-320,1,0,0,0,0,0\n1,0,0,0,0,0,0\n"));
    assert_eq!(l, 4, "{m}");
    assert!(m.contains("lines 2 and 4") && !m.contains("rows"), "{m}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn array_errors_say_index() {
    let a = [[0.0; 3]; 3];
    let m = message(&FlightTable::new(&[0.0, 1.0, 1.0], &a, &a).unwrap_err());
    assert!(m.contains("at index 2") && !m.contains("row"), "{m}");
    let m = message(&FlightTable::new(&[0.0, 1e-320], &[[0.0; 3], [1.0, 0.0, 0.0]], &a[..2]).unwrap_err());
    assert!(m.contains("index 0 and 1") && !m.contains("rows"), "{m}");
}

// --- item 10: `at` in seconds, serde in user words ------------------------------------------------

fn requirement(at: &str) -> String {
    format!("[[requirement]]\nquantity = \"dx\"\nat = {at}\nlimit = 100.0\n")
}

#[test]
fn at_takes_a_time_in_seconds_and_uses_the_nearest_output_time() {
    for (at, value) in [("30.0", 30.0), ("30", 30.0), ("0.25", 0.25)] {
        let r = Requirements::from_toml_str(&requirement(at)).unwrap();
        assert_eq!(r.requirement[0].at, At::Time(value), "{at}");
    }
    assert_eq!(Requirements::from_toml_str(&requirement("\"max\"")).unwrap().requirement[0].at, At::Max);
    // A bias along body X: dx = b t^2 / 2, largest at the end; at 0.52 s the nearest output time is 0.5 s.
    let s = Scenario::from_toml_str(&format!(
        "{BASE}[gravity]\nmu_m3_s2 = 0.0\n[accelerometer]\nbias_m_s2 = [1.0, 0.0, 0.0]\n"
    ))
    .unwrap();
    let v = s
        .inputs()
        .and_then(|i| {
            check(&i, &Requirements::from_toml_str(&(requirement("0.52") + &requirement("\"end\""))).unwrap())
        })
        .unwrap();
    assert_eq!(v.results[0].t_s, 0.5);
    assert!((v.results[0].achieved - 0.125).abs() < 1e-12, "{}", v.results[0].achieved);
    assert!((v.results[1].achieved - 0.5).abs() < 1e-12);
    assert_eq!(v.results[0].name, "dx at 0.52 s value");
    // Times outside the flight name the requirement; so does a time that is not finite.
    for (text, i) in [(requirement("1.5"), 0), (requirement("\"end\"") + &requirement("-0.5"), 1)] {
        let e = s.inputs().and_then(|i| check(&i, &Requirements::from_toml_str(&text).unwrap())).unwrap_err();
        let m = message(&e);
        assert!(m.contains(&format!("requirement[{i}].at")) && m.contains("outside"), "{m}");
    }
    let m = message(&Requirements::from_toml_str(&requirement("nan")).unwrap_err());
    assert!(m.contains("requirement[0].at"), "{m}");
    let m = message(&Requirements::from_toml_str(&requirement("\"soon\"")).unwrap_err());
    assert!(m.contains("\"end\", \"max\" or a time in seconds") && m.contains("soon"), "{m}");
    // Written back as it was read.
    let r = Requirements::from_toml_str(&requirement("30.0")).unwrap();
    assert!(toml::to_string(&r).unwrap().contains("at = 30.0"));
}

#[test]
fn parse_errors_show_no_serde_internals() {
    let cases: Vec<(String, bool, &str)> = vec![
        (format!("gravity = 3\n{BASE}"), false, "[gravity]"),
        ("duration_s = 1.0\nstep_s = 0.1\nflight = 3\n".into(), false, "[flight]"),
        (format!("initial = 3\n{BASE}"), false, "[initial]"),
        (format!("initial_errors = 3\n{BASE}"), false, "[initial_errors]"),
        (format!("accelerometer = 3\n{BASE}"), false, "[accelerometer]"),
        (format!("gyro = 3\n{BASE}"), false, "[gyro]"),
        (format!("uncertainty = 3\n{BASE}"), false, "[uncertainty]"),
        ("duration_s = 1.0\nstep_s = 0.1\nflight = { segment = [3] }\n".into(), false, "[[flight.segment]]"),
        (format!("output_every = 1.5\n{BASE}"), false, "a whole number"),
        (format!("output_every = -1\n{BASE}"), false, "a whole number"),
        ("duration_s = \"long\"\nstep_s = 0.1\n".into(), false, "a number"),
        ("[]".into(), true, "a table of the scenario's keys"),
        ("3".into(), true, "a table of the scenario's keys"),
        (
            r#"{"duration_s": 1.0, "step_s": 0.1, "flight": {"segment": [{"duration_s": 1.0}]}, "gravity": 3}"#.into(),
            true,
            "[gravity]",
        ),
        (r#"{"duration_s": 1.0, "step_s": 0.1, "flight": {"segment": [3]}}"#.into(), true, "[[flight.segment]]"),
        (format!("attitude_extraction = 3\n{BASE}"), false, "a name in quotes"),
    ];
    for (text, json, expected) in cases {
        let e = if json { Scenario::from_json_str(&text) } else { Scenario::from_toml_str(&text) }.unwrap_err();
        let m = message(&e);
        assert!(m.contains(expected), "{text:?}: {m}");
        for internal in ["struct ", "Spec", " elements", "usize", "f64", "unit variant", "string only", "wanted"] {
            assert!(!m.contains(internal), "{text:?}: {m}");
        }
    }
    for (text, expected) in [
        ("requirement = 3\n", "a list"),
        ("[[requirement]]\nquantity = 3\nlimit = 1.0\n", "a name in quotes"),
        ("[requirement]\nquantity = \"dx\"\n", "[[...]] tables"),
        ("requirement = [3]\n", "a [[requirement]] table"),
        ("[[requirement]]\nquantity = \"dx\"\nlimit = \"a\"\n", "expected a number"),
    ] {
        let m = message(&Requirements::from_toml_str(text).unwrap_err());
        assert!(m.contains(expected), "{text:?}: {m}");
        for internal in ["struct ", "Requirements", "Requirement ", "enum ", "f64", "sequence", "map"] {
            assert!(!m.contains(internal), "{text:?}: {m}");
        }
    }
    assert_eq!(
        sins::error::in_user_words("expected struct Other with 2 elements here"),
        "expected a table (Other) here"
    );
}

// --- item 11: absurd sensor errors refused up front -----------------------------------------------

/// Refused by `TriadErrors::validate`, so a file, a `Problem` and a batch row give the same
/// message: the parameter's SI name and value, the bound and a hint.
#[test]
fn absurd_sensor_errors_are_refused_naming_the_key() {
    for (section, key, unit_key) in [
        ("accelerometer", "scale = [0.0, 1e300, 0.0]", "accelerometer.scale[1]"),
        ("gyro", "scale = [0.0, 0.0, -2e3]", "gyro.scale[2]"),
        (
            "accelerometer",
            "nonorthogonality_arcmin = [0.0, 0.0, 0.0, 1e300, 0.0, 0.0]",
            "accelerometer.nonorthogonality[3]",
        ),
        ("accelerometer", "bias_m_s2 = [1e300, 0.0, 0.0]", "accelerometer.bias[0]"),
        ("gyro", "bias_deg_h = [0.0, 1e300, 0.0]", "gyro.bias[1]"),
    ] {
        let s = Scenario::from_toml_str(&format!("{BASE}[{section}]\n{key}\n")).unwrap();
        let e = s.to_problem().unwrap_err();
        let m = message(&e);
        assert!(matches!(e, SinsError::OutOfRange { .. }), "{m}");
        assert!(m.contains(unit_key) && !m.contains("Earth") && !m.contains("step"), "{m}");
    }
    // The same bound on a Problem built in code, in SI names.
    let mut p = Scenario::from_toml_str(BASE).unwrap().to_problem().unwrap();
    p.accelerometer.scale.y = 1e300;
    let m = message(&p.run_linear().unwrap_err());
    assert!(m.contains("accelerometer.scale[1]") && m.contains("1e3"), "{m}");
    // A divergence that does happen names the likely causes, not only the step.
    let m = message(&SinsError::Diverged { t_s: 1.0 });
    assert!(m.contains("t = 1.0 s") && m.contains("overflow") && m.contains("sensor errors"), "{m}");
    // Large but meaningful errors still run.
    let s = Scenario::from_toml_str(&format!("{BASE}[gyro]\nscale = [0.5, 0.5, 0.5]\nbias_deg_h = [1e4, 0.0, 0.0]\n"))
        .unwrap();
    assert!(s.to_problem().unwrap().run_linear().is_ok());
}

// --- item 5: spreads whose squares overflow -------------------------------------------------------

#[test]
fn absurd_spreads_are_refused_naming_the_key() {
    for (section, key, named) in [
        ("gyro", "scale = [0.0, 0.0, 1e200]", "uncertainty.gyro.scale[2]"),
        ("accelerometer", "bias_m_s2 = [1e160, 0.0, 0.0]", "uncertainty.accelerometer.bias_m_s2[0]"),
        ("initial_errors", "position_m = [0.0, 1e200, 0.0]", "uncertainty.initial_errors.position_m[1]"),
    ] {
        let text = format!("{BASE}[uncertainty]\ndistribution = \"normal\"\n[uncertainty.{section}]\n{key}\n");
        let e = Scenario::from_toml_str(&text).unwrap().uncertainty_si().unwrap_err();
        let m = message(&e);
        assert!(m.contains(named) && m.contains("at most"), "{m}");
    }
    let text =
        format!("{BASE}[uncertainty]\ndistribution = \"uniform\"\n[uncertainty.gyro]\nscale = [0.0, 0.0, 1e200]\n");
    let m = message(&Scenario::from_toml_str(&text).unwrap().uncertainty_si().unwrap_err());
    assert_eq!(m, "uncertainty.gyro.scale[2] = 1e200 is invalid: a spread must be finite, >= 0 and at most 1000.0");
}

// --- item 17: formats ---------------------------------------------------------------------------

const INLINE: &str =
    "duration_s = 1.0\nstep_s = 0.1\n[flight]\nt_s = [0.0, 1.0]\naccel_m_s2 = [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]\n";

#[test]
fn inline_flights_take_rate_deg_s_too() {
    let deg = Scenario::from_toml_str(&format!("{INLINE}rate_deg_s = [[0.0, 0.0, 10.0], [0.0, 0.0, 10.0]]\n")).unwrap();
    let rad = Scenario::from_toml_str(&format!(
        "{INLINE}rate_rad_s = [[0.0, 0.0, {r}], [0.0, 0.0, {r}]]\n",
        r = 10.0_f64.to_radians()
    ))
    .unwrap();
    let (a, b) = (deg.to_problem().unwrap().run_linear().unwrap(), rad.to_problem().unwrap().run_linear().unwrap());
    assert_eq!(a.angles_rad, b.angles_rad);
    let both = format!(
        "{INLINE}rate_deg_s = [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]\nrate_rad_s = [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]\n"
    );
    let m = message(&Scenario::from_toml_str(&both).unwrap().to_problem().unwrap_err());
    assert!(m.contains("rate_deg_s") && m.contains("rate_rad_s"), "{m}");
    let m = message(&Scenario::from_toml_str(INLINE).unwrap().to_problem().unwrap_err());
    assert!(m.contains("rate_deg_s") && m.contains("rate_rad_s"), "{m}");
    let short = format!("{INLINE}rate_deg_s = [[0.0, 0.0, 1.0]]\n");
    let m = message(&Scenario::from_toml_str(&short).unwrap().to_problem().unwrap_err());
    assert!(m.contains("flight.rate_deg_s"), "{m}");
}

#[test]
fn a_scenario_written_out_reads_back_from_anywhere() {
    let dir = folder("round-trip");
    std::fs::write(dir.join("flight.csv"), format!("{HEADER}0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n")).unwrap();
    std::fs::write(dir.join("s.toml"), "duration_s = 1.0\nstep_s = 0.1\n[flight]\ncsv = \"flight.csv\"\n").unwrap();
    let s = Scenario::from_file(dir.join("s.toml")).unwrap();
    for back in [
        Scenario::from_json_str(&s.to_json_string().unwrap()).unwrap(),
        Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap(),
    ] {
        assert_eq!(back.flight.csv.as_deref(), Some(dir.join("flight.csv").as_path()));
        assert!(back.to_problem().is_ok(), "read back without a base_dir");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn header_of(bytes: &[u8]) -> Vec<String> {
    String::from_utf8(bytes.to_vec()).unwrap().lines().next().unwrap().split(',').map(str::to_owned).collect()
}

#[test]
fn budget_and_stats_tables_have_the_phi_columns() {
    let text = format!(
        "{BASE}[accelerometer]\nbias_m_s2 = [0.1, 0.0, 0.0]\n[gyro]\nbias_deg_h = [10.0, 0.0, 0.0]\n\
         [uncertainty]\ndistribution = \"normal\"\n[uncertainty.gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\n"
    );
    let s = Scenario::from_toml_str(&text).unwrap();
    let b = budget(&s.to_problem().unwrap(), None).unwrap();
    let components = sins::run::COMPONENTS.map(str::to_owned);
    for (write, first) in [
        (Box::new(|out: &mut Vec<u8>| b.write_csv(out).is_ok()) as Box<dyn Fn(&mut Vec<u8>) -> bool>, "source"),
        (Box::new(|out: &mut Vec<u8>| b.write_groups_csv(out).is_ok()), "group"),
    ] {
        let mut out = Vec::new();
        assert!(write(&mut out));
        let header = header_of(&out);
        assert_eq!(header[0], first);
        assert_eq!(header[1..], components[..], "{header:?}");
    }
    // The gyro bias about X turns the attitude about X: phi_x is in the budget.
    let mut out = Vec::new();
    b.write_csv(&mut out).unwrap();
    let total = String::from_utf8(out).unwrap().lines().last().unwrap().to_owned();
    let phi_x: f64 = total.split(',').nth(10).unwrap().parse().unwrap();
    assert!(phi_x != 0.0, "{total}");

    let stats = s.inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(10, 1, 0))).unwrap();
    let mut out = Vec::new();
    stats.write_csv(&mut out).unwrap();
    let header = header_of(&out);
    let mut expected = vec!["t".to_owned()];
    for block in ["sigma", "mean", "mc_mean", "mc_sigma"] {
        expected.extend(components.iter().map(|c| format!("{block}_{c}")));
    }
    assert_eq!(header, expected);
}

#[test]
fn check_json_names_the_binding_requirement() {
    let s = Scenario::from_toml_str(&format!(
        "{BASE}[gravity]\nmu_m3_s2 = 0.0\n[accelerometer]\nbias_m_s2 = [1.0, 0.0, 0.0]\n"
    ))
    .unwrap();
    let r =
        Requirements::from_toml_str("[[requirement]]\nname = \"final dx\"\nquantity = \"dx\"\nlimit = 1.0\n").unwrap();
    let v = s.inputs().and_then(|i| check(&i, &r)).unwrap();
    let json: serde_json::Value = serde_json::from_str(&v.to_json_string().unwrap()).unwrap();
    assert_eq!(json["results"][0]["name"], "final dx");
    assert_eq!(json["results"][0]["t_s"], 1.0);
    let a = &json["allocation"][0];
    assert_eq!(a["group"], "accelerometer.bias");
    assert_eq!(a["binding"], "final dx");
    assert_eq!(a["binding_index"], 0);
    assert_eq!(json["uniform"]["binding"], "final dx");
    let loose = Requirements::from_toml_str("[[requirement]]\nquantity = \"dy\"\nlimit = 1.0\n").unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&s.inputs().and_then(|i| check(&i, &loose)).unwrap().to_json_string().unwrap()).unwrap();
    assert!(json["allocation"][0]["binding"].is_null() && json["allocation"][0]["binding_index"].is_null());
}

// --- issue 18: a maximum over every step of a very long flight -----------------------------------

/// A flight of 1.1e7 steps kept every 10 000th: fine for its output rows, beyond the row limit at
/// every step (issue 18: the every-step error used to say `raise output_every`, which cannot help).
fn long_flight() -> Problem {
    Scenario::from_toml_str(
        "duration_s = 11000.0\nstep_s = 0.001\noutput_every = 10000\n[flight]\n[[flight.segment]]\n\
         duration_s = 11000.0\naccel_m_s2 = [0.0, 9.8, 0.0]\n[uncertainty]\ndistribution = \"normal\"\n\
         [uncertainty.gyro]\nbias_deg_h = [1.0, 1.0, 1.0]\nangle_random_walk_deg_rt_h = [0.1, 0.1, 0.1]\n",
    )
    .unwrap()
    .to_problem()
    .unwrap()
}

fn assert_names_step_s(e: &SinsError, what: &str) {
    match e {
        SinsError::OutOfRange { field, value, reason } => {
            assert_eq!((field.as_str(), *value), ("step_s", 0.001), "{e}");
            assert!(reason.contains(&format!("a maximum over every step needs {what} at every step")), "{reason}");
            assert!(reason.contains("lengthen step_s") && !reason.contains("raise output_every"), "{reason}");
        }
        other => panic!("{what}: {other:?}"),
    }
}

#[test]
fn a_maximum_over_every_step_names_step_s_not_output_every() {
    let p = long_flight();
    assert_eq!(p.validate().unwrap().output_rows(), 1101, "the run itself is fine");
    assert_names_step_s(&sins::run::Sensitivity::compute_every_step(&p).unwrap_err(), "the sensitivities");
    let noise = sins::model::NoiseModel {
        gyro: sins::model::TriadNoise { white: [1e-4; 3], ..Default::default() },
        ..Default::default()
    };
    assert_names_step_s(
        &sins::analysis::NoiseCovariance::compute_every_step(&p, &noise).unwrap_err(),
        "the noise covariance",
    );
    // Through the requirements: `at = "max"` is what asks for every step.
    let requirements =
        Requirements::from_toml_str("[[requirement]]\nquantity = \"dx\"\nat = \"max\"\nlimit = 1.0\n").unwrap();
    assert_names_step_s(&check(&sins::analysis::Inputs::new(p), &requirements).unwrap_err(), "the sensitivities");
}
