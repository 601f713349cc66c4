//! Flights given as geodetic (aircraft) trajectories (docs/METHOD.md section 9, "Geodetic
//! trajectories"): the sensor truth at rest and in straight-and-level flight against closed forms
//! derived here, the conversion read back, pyins's columns, the `[launch]` site, the bad inputs and
//! the forward-right-down sensor truth.
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use sins::flight::Geodetic;
use sins::model::{EARTH_RATE_RAD_S, J2_EARTH, MU_EARTH_M3_S2, WGS84_A_M, WGS84_E2, WGS84_F};
use sins::{Flight, Problem, Scenario, SinsError};
use std::fmt::Write;

/// `C_bn`, forward-right-down to north-east-down, from roll, pitch, heading (rad): nalgebra's
/// Euler angles are `R_z(yaw) R_y(pitch) R_x(roll)`, the aircraft convention.
fn frd_to_ned(roll: f64, pitch: f64, heading: f64) -> Matrix3<f64> {
    Rotation3::from_euler_angles(roll, pitch, heading).into_inner()
}

/// A forward-right-down vector in sins' body axes (X forward, Y up, Z right).
fn sins_from_frd(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.z, v.y)
}

/// Somigliana's normal gravity on WGS84 (NIMA TR8350.2, eqs. 4-1 and 4-3) at latitude `lat` (rad)
/// and height `h` (m), m/s^2: the gravity plus the centrifugal acceleration of a point at rest on
/// the Earth, along the ellipsoid's normal (down), with the WGS84 GM = 3.986004418e14 and the
/// whole normal field, not J2 alone.
fn normal_gravity(lat: f64, h: f64) -> f64 {
    let (gamma_e, k, m) = (9.780_325_335_9, 0.001_931_852_652_41, 0.003_449_786_506_84);
    let s2 = lat.sin().powi(2);
    let surface = gamma_e * (1.0 + k * s2) / (1.0 - WGS84_E2 * s2).sqrt();
    surface * (1.0 - 2.0 / WGS84_A_M * (1.0 + WGS84_F + m - 2.0 * WGS84_F * s2) * h + 3.0 * h * h / WGS84_A_M.powi(2))
}

/// A geodetic trajectory CSV with the sins header, full precision: rows of
/// `(t, lat, lon, alt, roll, pitch, heading)` in degrees and m.
fn sins_csv(rows: &[[f64; 7]]) -> String {
    let mut text = "t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg\n".to_owned();
    for r in rows {
        writeln!(text, "{:?},{:?},{:?},{:?},{:?},{:?},{:?}", r[0], r[1], r[2], r[3], r[4], r[5], r[6]).unwrap();
    }
    text
}

/// The same rows under pyins's names, in pyins's order (`time` first, velocities before the angles).
fn pyins_csv(rows: &[[f64; 7]], velocity: &[[f64; 3]]) -> String {
    let mut text = "time,lat,lon,alt,VN,VE,VD,roll,pitch,heading\n".to_owned();
    for (r, v) in rows.iter().zip(velocity) {
        writeln!(
            text,
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            r[0], r[1], r[2], r[3], v[0], v[1], v[2], r[4], r[5], r[6]
        )
        .unwrap();
    }
    text
}

/// A scratch folder for one test's files.
fn folder(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("sins-geodetic-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The problem of `scenario` (TOML, with `trajectory_csv = "traj.csv"`) beside `csv` in `dir`.
fn problem(dir: &std::path::Path, scenario: &str, csv: &str) -> sins::Result<Problem> {
    std::fs::write(dir.join("traj.csv"), csv).unwrap();
    std::fs::write(dir.join("s.toml"), scenario).unwrap();
    Scenario::from_file(dir.join("s.toml"))?.to_problem()
}

fn scenario_text(duration_s: f64, extra: &str) -> String {
    format!("duration_s = {duration_s:?}\nstep_s = 0.1\n[flight]\ntrajectory_csv = \"traj.csv\"\n{extra}")
}

/// At rest at 45 deg N, 10 deg E, 100 m, tilted (roll 2, pitch -3, heading 30 deg): 10 min at 1 Hz.
fn at_rest_rows() -> Vec<[f64; 7]> {
    (0..=600).map(|k| [f64::from(k), 45.0, 10.0, 100.0, 2.0, -3.0, 30.0]).collect()
}

#[test]
fn at_rest_the_gyros_read_the_earth_rate_and_the_accelerometers_the_local_gravity() {
    let dir = folder("rest");
    let (lat, roll, pitch, heading) =
        (45.0_f64.to_radians(), 2.0_f64.to_radians(), -3.0_f64.to_radians(), 30.0_f64.to_radians());
    // In body axes: NED to FRD is C_bn^T, then FRD to sins' axes.
    let c_nb = frd_to_ned(roll, pitch, heading).transpose();
    let earth_rate = sins_from_frd(&(c_nb * (EARTH_RATE_RAD_S * Vector3::new(lat.cos(), 0.0, -lat.sin()))));
    let up_force = sins_from_frd(&(c_nb * Vector3::new(0.0, 0.0, -normal_gravity(lat, 100.0))));
    // Without [launch] (the first sample is the site) and with a site 20 km away: the sensor truth
    // in body axes does not depend on the frame.
    for launch in ["", "[launch]\nlatitude_deg = 45.1\nlongitude_deg = 10.2\nheight_m = 0.0\nazimuth_deg = 120.0\n"] {
        let p = problem(&dir, &scenario_text(600.0, launch), &sins_csv(&at_rest_rows())).unwrap();
        assert!(p.geodetic_flight && p.launch.is_some());
        assert!(!p.gravity.is_point_mass(), "J2 by default with a site");
        let truth = p.sensor_truth().unwrap();
        let (mut rate_gap, mut magnitude_gap, mut direction_gap) = (0.0_f64, 0.0_f64, 0.0_f64);
        for (w, f) in truth.rate_rad_s.iter().zip(&truth.accel_m_s2) {
            rate_gap = rate_gap.max((w - earth_rate).norm());
            magnitude_gap = magnitude_gap.max((f.norm() - up_force.norm()).abs());
            direction_gap = direction_gap.max(f.normalize().cross(&up_force.normalize()).norm());
        }
        println!(
            "at rest ({}): |omega - Omega_E in body| {rate_gap:.2e} rad/s; |W| - normal gravity {magnitude_gap:.2e} m/s^2, \
             direction {direction_gap:.2e} rad",
            if launch.is_empty() { "site = first sample" } else { "a [launch] site 20 km away" }
        );
        assert!(rate_gap < 1e-9, "{rate_gap:e}");
        // The J2 model departs from the normal field by its mu (the article's 3.986e14 against
        // WGS84's 3.986004418e14: -1.1e-5 m/s^2) and by J4 and beyond, which it leaves out: with
        // J4 = -2.37e-6, 5 (mu/r^2) J4 P4(sin B) = +4.7e-5 m/s^2 down at 45 deg, together 3.6e-5
        // (measured 3.7e-5); J4's pull toward the equator, (mu/r^2) J4 dP4/dB = 1.45e-5 m/s^2,
        // tilts the plumb line by 1.5e-6 rad (measured 1.5e-6). Bounds: 5e-5 m/s^2 (5 micro-g)
        // and 3e-6 rad.
        assert!(magnitude_gap < 5e-5, "{magnitude_gap:e}");
        assert!(direction_gap < 3e-6, "{direction_gap:e}");
        // A vehicle at rest: the nominal stays on the trajectory.
        let closure = p.run_linear().unwrap().closure.unwrap();
        assert!(closure.max_position_gap_m < 1e-3 && closure.max_attitude_gap_rad < 1e-9, "{closure:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Straight and level flight due east along the equator at 200 m/s and 10 km, for 10 min at
/// 1 Hz: the longitude grows at `v / (a + h)` (the prime-vertical radius at the equator is `a`).
fn equator_rows() -> (Vec<[f64; 7]>, Vec<[f64; 3]>) {
    let (v, h) = (200.0, 10_000.0);
    let rows = (0..=600)
        .map(|k| {
            let t = f64::from(k);
            [t, 0.0, -30.0 + (v * t / (WGS84_A_M + h)).to_degrees(), h, 0.0, 0.0, 90.0]
        })
        .collect();
    (rows, vec![[0.0, v, 0.0]; 601])
}

#[test]
fn straight_and_level_flight_east_on_the_equator_matches_its_hand_derivation() {
    let dir = folder("equator");
    let (rows, velocity) = equator_rows();
    let (v, r) = (200.0, WGS84_A_M + 10_000.0);
    // By hand. The aircraft turns about the Earth's axis (north, here) at Omega + v/r: the Earth's
    // rate plus the transport rate. Heading east and level, FRD is (east, south, down), so north
    // is -y_frd, which is -Z in sins' axes (Z = y_frd).
    let rate = Vector3::new(0.0, 0.0, -(EARTH_RATE_RAD_S + v / r));
    // It moves on a circle of radius r about the axis at that rate: its acceleration is
    // (Omega + v/r)^2 r toward the centre (centrifugal Omega^2 r, Coriolis 2 Omega v, and v^2/r).
    // Gravity at the equator (zeta = 0 in (9.1)): mu/r^2 + 1.5 J2 mu a^2/r^4 toward the centre.
    // The specific force is their difference, up, which is +Y in sins' axes.
    let gravity = MU_EARTH_M3_S2 / (r * r) + 1.5 * J2_EARTH * MU_EARTH_M3_S2 * WGS84_A_M.powi(2) / r.powi(4);
    let force = Vector3::new(0.0, gravity - (EARTH_RATE_RAD_S + v / r).powi(2) * r, 0.0);
    for with_velocity in [false, true] {
        let csv = if with_velocity { pyins_csv(&rows, &velocity) } else { sins_csv(&rows) };
        let p = problem(&dir, &scenario_text(600.0, ""), &csv).unwrap();
        let truth = p.sensor_truth().unwrap();
        let (mut rate_gap, mut force_gap) = (0.0_f64, 0.0_f64);
        for (w, f) in truth.rate_rad_s.iter().zip(&truth.accel_m_s2) {
            rate_gap = rate_gap.max((w - rate).norm());
            force_gap = force_gap.max((f - force).norm());
        }
        let closure = p.run_linear().unwrap().closure.unwrap();
        println!(
            "east on the equator ({}): |omega - hand| {rate_gap:.2e} rad/s (of {:.3e}), |W - hand| {force_gap:.2e} m/s^2 \
             (of {:.4}); closure {:.2e} m, {:.2e} rad",
            if with_velocity { "pyins columns with VN, VE, VD" } else { "sins columns" },
            rate.norm(),
            force.norm(),
            closure.max_position_gap_m,
            closure.max_attitude_gap_rad
        );
        assert!(rate_gap < 1e-12, "{rate_gap:e}");
        // The positions' rounding (1e-9 m at 6400 km) over dt^2, through the fit's weights.
        assert!(force_gap < 1e-7, "{force_gap:e}");
        assert!(closure.max_position_gap_m < 1e-5 && closure.max_attitude_gap_rad < 1e-12, "{closure:?}");
        // The same truth in forward-right-down: north is -y, up is -z.
        let frd = truth.in_frd();
        for (w, f) in frd.rate_rad_s.iter().zip(&frd.accel_m_s2) {
            assert!((w - Vector3::new(0.0, -(EARTH_RATE_RAD_S + v / r), 0.0)).norm() < 1e-12, "{w:?}");
            assert!((f - Vector3::new(0.0, 0.0, -force.y)).norm() < 1e-7, "{f:?}");
        }
        let increments = p.sensor_increments().unwrap();
        let frd_increments = increments.in_frd();
        for (a, b) in increments.dv_m_s.iter().zip(&frd_increments.dv_m_s) {
            assert_eq!(*b, Vector3::new(a.x, a.z, -a.y));
        }
        for (a, b) in increments.dtheta_rad.iter().zip(&frd_increments.dtheta_rad) {
            assert_eq!(*b, Vector3::new(a.x, a.z, -a.y));
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A flight that climbs, turns through north (heading 340 to 20 deg, through 360) and rolls and
/// pitches as it does, at 10 Hz over 120 s, as sins rows and NED velocities.
fn turning_rows() -> (Vec<[f64; 7]>, Vec<[f64; 3]>) {
    let (mut lat, mut lon, mut rows, mut velocities) =
        (50.0_f64.to_radians(), 8.0_f64.to_radians(), Vec::new(), Vec::new());
    let heading = |t: f64| (340.0 + 40.0 * (1.0 - (std::f64::consts::PI * t / 120.0).cos()) / 2.0).rem_euclid(360.0);
    let (v, climb) = (150.0, 5.0);
    let dt = 0.1;
    for k in 0..=1200 {
        let t = f64::from(k) * dt;
        let h = 2000.0 + climb * t;
        let psi = heading(t).to_radians();
        let (vn, ve) = (v * psi.cos(), v * psi.sin());
        rows.push([
            t,
            lat.to_degrees(),
            lon.to_degrees(),
            h,
            5.0 * (0.1 * t).sin(),
            2.0 + (0.05 * t).cos(),
            heading(t),
        ]);
        velocities.push([vn, ve, -climb]);
        // Euler steps are enough: the samples need only be a smooth curve.
        let n = WGS84_A_M / (1.0 - WGS84_E2 * lat.sin().powi(2)).sqrt();
        let m = WGS84_A_M * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * lat.sin().powi(2)).powf(1.5);
        lat += vn / (m + h) * dt;
        lon += ve / ((n + h) * lat.cos()) * dt;
    }
    (rows, velocities)
}

#[test]
fn geodetic_to_inertial_and_back_reads_the_samples() {
    let dir = folder("round-trip");
    let (rows, _) = turning_rows();
    assert!(rows.iter().any(|r| r[6] > 350.0) && rows.iter().any(|r| r[6] < 10.0), "through 360");
    let p = problem(&dir, &scenario_text(120.0, ""), &sins_csv(&rows)).unwrap();
    let frame = p.launch.unwrap();
    let Flight::Trajectory(flight) = &p.flight else { panic!("a trajectory") };
    // Back, written out here: the Earth-fixed launch axes turned by -Omega t about the Earth's
    // axis, ECEF, geodetic; the attitude through NED and FRD.
    let axis = Unit::new_normalize(frame.earth_rate_rad_s);
    let (mut position_gap, mut angle_gap) = (0.0_f64, 0.0_f64);
    let mut cursor = 0;
    for row in &rows {
        let point = flight.trajectory.point(&mut cursor, row[0]);
        let to_earth = Rotation3::from_axis_angle(&axis, -EARTH_RATE_RAD_S * (row[0] - rows[0][0])).into_inner();
        let c = frame.earth_center_m;
        let ecef = frame.site_ecef_m + frame.launch_to_ecef * (to_earth * (point.r_m - c) + c);
        let back = Geodetic::from_ecef(&ecef);
        let given =
            Geodetic { latitude_rad: row[1].to_radians(), longitude_rad: row[2].to_radians(), height_m: row[3] };
        position_gap = position_gap.max((back.to_ecef() - given.to_ecef()).norm());
        let [north, east, up] = back.north_east_up();
        let ned = Matrix3::from_columns(&[north, east, -up]);
        // sins' body axes to FRD: the columns X, Z, -Y of FRD's x, y, z.
        let sins_to_frd = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
        let c_bn = ned.transpose() * frame.launch_to_ecef * to_earth * point.a * sins_to_frd.transpose();
        let (roll, pitch, heading) = Rotation3::from_matrix_unchecked(c_bn).euler_angles();
        let wrapped = |a: f64| (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        for (got, want) in [(roll, row[4]), (pitch, row[5]), (heading, row[6])] {
            angle_gap = angle_gap.max(wrapped(got - want.to_radians()).abs());
        }
        position_gap = position_gap.max((back.latitude_rad - given.latitude_rad).abs() * WGS84_A_M);
    }
    println!("geodetic -> inertial -> geodetic: position {position_gap:.2e} m, angles {angle_gap:.2e} rad");
    assert!(position_gap < 1e-6, "{position_gap:e}");
    assert!(angle_gap < 1e-9, "{angle_gap:e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The turning flight's rows as a sins CSV with the velocities, sins names in sins order.
fn sins_csv_with_velocity(rows: &[[f64; 7]], velocity: &[[f64; 3]]) -> String {
    let mut text = "t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg,vn_m_s,ve_m_s,vd_m_s\n".to_owned();
    for (r, v) in rows.iter().zip(velocity) {
        writeln!(
            text,
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            r[0], r[1], r[2], r[3], r[4], r[5], r[6], v[0], v[1], v[2]
        )
        .unwrap();
    }
    text
}

const SENSORS: &str = "[accelerometer]\nbias_m_s2 = [3e-4, -2e-4, 1e-4]\n[gyro]\nbias_deg_h = [0.01, -0.005, 0.008]\n";

#[test]
fn pyins_columns_and_inline_arrays_give_the_same_run_as_the_sins_columns() {
    let dir = folder("pyins");
    let (rows, velocity) = turning_rows();
    let scenario = scenario_text(120.0, SENSORS);
    let sins_run = problem(&dir, &scenario, &sins_csv_with_velocity(&rows, &velocity)).unwrap().run_linear().unwrap();
    let pyins_run = problem(&dir, &scenario, &pyins_csv(&rows, &velocity)).unwrap().run_linear().unwrap();
    assert!(sins_run.dr_m.last().unwrap().norm() > 1.0, "errors worth comparing");
    assert_eq!(sins_run.dr_m, pyins_run.dr_m);
    assert_eq!(sins_run.dv_m_s, pyins_run.dv_m_s);
    assert_eq!(sins_run.angles_rad, pyins_run.angles_rad);
    assert_eq!(
        sins_run.earth.as_ref().map(|e| e.row(e.len() - 1)),
        pyins_run.earth.as_ref().map(|e| e.row(e.len() - 1))
    );
    // Inline, under either set of names.
    let column = |i: usize| rows.iter().map(|r| r[i]).collect::<Vec<f64>>();
    let v = |i: usize| velocity.iter().map(|r| r[i]).collect::<Vec<f64>>();
    for names in [
        ["t_s", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "heading_deg", "vn_m_s", "ve_m_s", "vd_m_s"],
        ["time", "lat", "lon", "alt", "roll", "pitch", "heading", "VN", "VE", "VD"],
    ] {
        let mut flight = serde_json::Map::new();
        for (k, name) in names.iter().enumerate() {
            flight.insert((*name).into(), serde_json::json!(if k < 7 { column(k) } else { v(k - 7) }));
        }
        let scenario = serde_json::json!({
            "duration_s": 120.0, "step_s": 0.1, "flight": flight,
            "accelerometer": {"bias_m_s2": [3e-4, -2e-4, 1e-4]}, "gyro": {"bias_deg_h": [0.01, -0.005, 0.008]},
        });
        let inline = Scenario::from_json_str(&scenario.to_string()).unwrap().to_problem().unwrap();
        assert!(inline.geodetic_flight);
        let run = inline.run_linear().unwrap();
        assert_eq!(run.dr_m, sins_run.dr_m, "{}", names[1]);
        assert_eq!(run.angles_rad, sins_run.angles_rad, "{}", names[1]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_launch_site_sets_the_frame_and_a_far_one_is_refused() {
    let dir = folder("site");
    let (rows, _) = turning_rows();
    let csv = sins_csv(&rows);
    let site = |lat: f64| format!("[launch]\nlatitude_deg = {lat:?}\nlongitude_deg = 8.0\nazimuth_deg = 0.0\n");
    // The first sample's own site: the frame's origin is at the first sample, X along its heading.
    let own = problem(&dir, &scenario_text(120.0, ""), &csv).unwrap();
    assert!(own.position_m.norm() < 1e-6, "{:?}", own.position_m);
    let frame = own.launch.unwrap();
    assert!((frame.site.azimuth_rad - 340.0_f64.to_radians()).abs() < 1e-15);
    assert_eq!(frame.site.site.height_m, 2000.0);
    // A [launch] site 20 km south of it: the first sample sits 20 km north (at 340 deg... of X = north).
    let p = problem(&dir, &scenario_text(120.0, &site(49.82)), &csv).unwrap();
    assert_eq!(p.launch.unwrap().site.site.latitude_rad, 49.82_f64.to_radians());
    assert!(
        p.position_m.x > 19_000.0 && p.position_m.x < 21_000.0 && (p.position_m.y - 2000.0).abs() < 100.0,
        "{:?}",
        p.position_m
    );
    // The body-axis sensor truth is the flight's, whatever the frame (to the rounding of the fit).
    let (a, b) = (own.sensor_truth().unwrap(), p.sensor_truth().unwrap());
    let gap = a.accel_m_s2.iter().zip(&b.accel_m_s2).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    let rate_gap = a.rate_rad_s.iter().zip(&b.rate_rad_s).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    let noise = own.trajectory_fit().unwrap().noise.accel_m_s2;
    println!(
        "the same flight from two sites: W {gap:.2e} m/s^2, omega {rate_gap:.2e} rad/s apart; the samples' rounding \
         puts {noise:.2e} m/s^2 RMS into W"
    );
    // Each frame's positions carry the rounding of ECEF (7e-10 m at 6400 km), which the fit's R''
    // multiplies by about 1/dt^2 = 100 s^-2 at 10 Hz: the two differ by that noise, not more.
    assert!(gap < 20.0 * noise.max(1e-7) && rate_gap < 1e-12, "{gap:e} {rate_gap:e}");
    // 1000 km off: a sign slip, refused naming [launch].
    match problem(&dir, &scenario_text(120.0, &site(-50.0)), &csv) {
        Err(SinsError::Invalid { field, reason }) => {
            assert_eq!(field, "launch");
            assert!(reason.contains("km from the [launch] site"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    // [initial] is the trajectory's, as for an inertial one.
    match problem(&dir, &scenario_text(120.0, "[initial]\nvelocity_m_s = [0.0, 0.0, 0.0]\n"), &csv) {
        Err(SinsError::Invalid { field, .. }) => assert_eq!(field, "initial"),
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_geodetic_trajectories_are_refused_naming_the_line_and_column() {
    let dir = folder("bad");
    let (rows, velocity) = turning_rows();
    let scenario = scenario_text(60.0, "");
    let error = |csv: &str| match problem(&dir, &scenario, csv) {
        Err(SinsError::Csv { row, column, reason, .. }) => (row, column, reason),
        other => panic!("{other:?}"),
    };
    // Sample k is on line k + 2 (the header is line 1).
    let spoiled = |sample: usize, column: usize, value: f64| {
        let mut r = rows.clone();
        r[sample][column] = value;
        sins_csv(&r)
    };
    for (sample, column, value, name, says) in [
        (5, 1, 90.5, "lat_deg", "-90 ..= 90"),
        (7, 1, -91.0, "lat_deg", "-90 ..= 90"),
        (3, 3, 1.5e6, "alt_m", "above the ellipsoid"),
        (3, 3, -1.5e5, "alt_m", "above the ellipsoid"),
        (4, 5, f64::NAN, "pitch_deg", "not finite"),
        (4, 2, f64::INFINITY, "lon_deg", "not finite"),
        (6, 0, 0.5, "t_s", "does not increase"),
        (10, 6, rows[10][6] + 40.0, "heading_deg", "not a wrap through 360"),
    ] {
        let (row, got, reason) = error(&spoiled(sample, column, value));
        println!("line {row}, column {got}: {reason}");
        assert_eq!((row, got.as_str()), (sample + 2, name), "{reason}");
        assert!(reason.contains(says), "{reason}");
    }
    // pyins's names are the ones named.
    let mut r = rows.clone();
    r[8][6] += 90.0;
    let (row, column, reason) = error(&pyins_csv(&r, &velocity));
    assert_eq!((row, column.as_str()), (10, "heading"), "{reason}");
    let mut r = rows.clone();
    r[9][0] = r[8][0];
    let (row, column, reason) = error(&pyins_csv(&r, &velocity));
    assert_eq!((row, column.as_str()), (11, "time"), "{reason}");
    // A header that mixes the inertial and the geodetic columns.
    let mixed = sins_csv(&rows).replacen("t_s,lat_deg,lon_deg,alt_m,", "t_s,lat_deg,lon_deg,z_m,", 1);
    let (row, column, reason) = error(&mixed);
    assert_eq!((row, column.as_str()), (1, "z_m"), "{reason}");
    assert!(reason.contains("mixes"), "{reason}");
    // A header with a geodetic column missing, or a velocity without its partners.
    let (row, column, reason) = error(&sins_csv(&rows).replacen(",heading_deg", ",yaw_deg", 1));
    assert_eq!((row, column.as_str()), (1, "yaw_deg"), "{reason}");
    let partial = "t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg,vn_m_s\n0.0,0,0,0,0,0,0,0\n";
    let (row, column, reason) = error(partial);
    assert_eq!((row, column.as_str()), (1, "header"), "{reason}");
    // A turn of 30 deg about the roll axis between samples is the trajectory's own limit, named
    // on the attitude columns.
    let mut r = rows.clone();
    for sample in r.iter_mut().skip(12) {
        sample[4] += 40.0;
    }
    let (row, column, reason) = error(&sins_csv(&r));
    assert_eq!((row, column.as_str()), (14, "roll_deg,pitch_deg,heading_deg"), "{reason}");
    // Inline arrays are named by their key and sample.
    let scenario = |lat: Vec<f64>| {
        serde_json::json!({
            "duration_s": 60.0, "step_s": 0.1,
            "flight": {"t_s": rows.iter().map(|r| r[0]).collect::<Vec<_>>(), "lat_deg": lat,
                       "lon_deg": rows.iter().map(|r| r[2]).collect::<Vec<_>>(),
                       "alt_m": rows.iter().map(|r| r[3]).collect::<Vec<_>>(),
                       "roll_deg": rows.iter().map(|r| r[4]).collect::<Vec<_>>(),
                       "pitch_deg": rows.iter().map(|r| r[5]).collect::<Vec<_>>(),
                       "heading_deg": rows.iter().map(|r| r[6]).collect::<Vec<_>>()},
        })
        .to_string()
    };
    let mut lat: Vec<f64> = rows.iter().map(|r| r[1]).collect();
    lat[5] = 95.0;
    let e = Scenario::from_json_str(&scenario(lat.clone())).unwrap().to_problem().unwrap_err();
    assert!(matches!(&e, SinsError::OutOfRange { field, .. } if field == "flight.lat_deg[5]"), "{e}");
    lat.pop();
    let e = Scenario::from_json_str(&scenario(lat)).unwrap().to_problem().unwrap_err();
    assert!(matches!(&e, SinsError::LengthMismatch { field, .. } if field == "flight.lat_deg"), "{e}");
    // Beside an inertial trajectory, refused naming [flight].
    let mut both: serde_json::Value = serde_json::from_str(&scenario(rows.iter().map(|r| r[1]).collect())).unwrap();
    both["flight"]["position_m"] = serde_json::json!(vec![[0.0; 3]; rows.len()]);
    let e = Scenario::from_json_str(&both.to_string()).unwrap().to_problem().unwrap_err();
    assert!(matches!(&e, SinsError::Invalid { field, .. } if field == "flight"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
