//! The errors in the local level of a geodetic (aircraft) flight (docs/METHOD.md section 9, "Errors
//! in the local level (aircraft)", eqs. 9.11-9.15): the first-order map against the exact difference
//! of the indicated and the true local-level quantities, the level change a pure position error
//! causes, a pure heading error, the heading wrap, the pitch singularity, and the run's histories.
//!
//! The exact side is built here from the frame's geometry alone: the indicated state
//! `(R + dR, V + dV, exp(skew(phi)) A)`, its geodetic position, the NED there, the velocity relative
//! to the Earth in it and roll, pitch, heading read from the body-to-NED matrix.
use nalgebra::{Matrix3, SVector, Vector3};
use sins::flight::{meridian_radius_m, prime_vertical_radius_m, Geodetic, LaunchFrame, LaunchSite};
use sins::model::{rotation_exp, NavState};
use sins::run::{ned_map, LocalLevel, NedErrors, NED_CSV_HEADER};
use sins::units::DEG;
use sins::{Problem, Scenario};
use std::f64::consts::PI;

fn frame(latitude_deg: f64, azimuth_deg: f64) -> LaunchFrame {
    LaunchSite::from_degrees(latitude_deg, 10.0, 100.0, azimuth_deg).unwrap().frame()
}

fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// sins' body (X forward, Y up, Z right) to forward-right-down, written out here.
fn frd() -> Matrix3<f64> {
    Matrix3::from_rows(&[Vector3::x().transpose(), Vector3::z().transpose(), -Vector3::y().transpose()])
}

/// NED to ECEF at `g`: columns north, east, down.
fn ned_to_ecef(g: &Geodetic) -> Matrix3<f64> {
    let [n, e, u] = g.north_east_up();
    Matrix3::from_columns(&[n, e, -u])
}

/// The ECEF position of a launch-frame point `t` after the frame was frozen.
fn ecef(frame: &LaunchFrame, t: f64, r: &Vector3<f64>) -> Vector3<f64> {
    let c = frame.to_earth_fixed(t);
    frame.site_ecef_m + frame.launch_to_ecef * (c * (r - frame.earth_center_m) + frame.earth_center_m)
}

/// What a navigator reads of a state: geodetic position, NED velocity relative to the Earth in
/// the NED of that position, roll, pitch, heading against that NED.
struct Reading {
    position: Geodetic,
    v_ned: Vector3<f64>,
    roll_pitch_heading: Vector3<f64>,
}

fn read(frame: &LaunchFrame, t: f64, x: &NavState) -> Reading {
    let c = frame.to_earth_fixed(t);
    let m = frame.launch_to_ecef;
    let position = Geodetic::from_ecef(&ecef(frame, t, &x.r_m));
    let to_ned = ned_to_ecef(&position).transpose();
    let v_rel = x.v_m_s - frame.earth_rate_rad_s.cross(&(x.r_m - frame.earth_center_m));
    let body_to_ned = to_ned * m * c * x.a * frd().transpose();
    let b = body_to_ned;
    Reading {
        position,
        v_ned: to_ned * m * c * v_rel,
        roll_pitch_heading: Vector3::new(b[(2, 1)].atan2(b[(2, 2)]), (-b[(2, 0)]).asin(), b[(1, 0)].atan2(b[(0, 0)])),
    }
}

/// The launch-frame state of an aircraft at `position` with NED velocity `v_ned` (relative to the
/// Earth) and roll, pitch, heading `rph`, `t` after the frame was frozen.
fn aircraft(frame: &LaunchFrame, t: f64, position: &Geodetic, v_ned: &Vector3<f64>, rph: &Vector3<f64>) -> NavState {
    let c = frame.to_earth_fixed(t);
    let m = frame.launch_to_ecef;
    let earth_fixed = m.transpose() * (position.to_ecef() - frame.site_ecef_m);
    let r = frame.earth_center_m + c.transpose() * (earth_fixed - frame.earth_center_m);
    let to_inertial = c.transpose() * m.transpose() * ned_to_ecef(position);
    let v = to_inertial * v_ned + frame.earth_rate_rad_s.cross(&(r - frame.earth_center_m));
    let a = to_inertial * rz(rph.z) * ry(rph.y) * rx(rph.x) * frd();
    NavState { r_m: r, v_m_s: v, a }
}

/// The exact errors, indicated minus true: position as latitude, longitude, height errors in
/// metres (`dB (M + h)`, `dL (N + h) cos B`, `-dh`), velocity, roll, pitch, heading (wrapped).
fn exact_errors(frame: &LaunchFrame, t: f64, truth: &NavState, sins: &NavState) -> SVector<f64, 9> {
    let (r0, r1) = (read(frame, t, truth), read(frame, t, sins));
    let (b, h) = (r0.position.latitude_rad, r0.position.height_m);
    let dl = r1.position.longitude_rad - r0.position.longitude_rad;
    let de = r1.roll_pitch_heading - r0.roll_pitch_heading;
    let dh = (de.z + PI).rem_euclid(2.0 * PI) - PI;
    SVector::<f64, 9>::from_column_slice(&[
        (r1.position.latitude_rad - b) * (meridian_radius_m(b) + h),
        dl * (prime_vertical_radius_m(b) + h) * b.cos(),
        -(r1.position.height_m - h),
        r1.v_ned.x - r0.v_ned.x,
        r1.v_ned.y - r0.v_ned.y,
        r1.v_ned.z - r0.v_ned.z,
        de.x,
        de.y,
        dh,
    ])
}

/// The 12 components of `(dR, dV, phi)` (the angle errors (9) do not enter the map: zero).
fn components(dr: &Vector3<f64>, dv: &Vector3<f64>, phi: &Vector3<f64>) -> SVector<f64, 12> {
    let mut x = SVector::<f64, 12>::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(dr);
    x.fixed_rows_mut::<3>(3).copy_from(dv);
    x.fixed_rows_mut::<3>(9).copy_from(phi);
    x
}

/// A fixed sequence of numbers in [-1, 1] (a linear congruential generator).
struct Numbers(u64);
impl Numbers {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64).mul_add(2.0, -1.0)
    }
    fn vector(&mut self) -> Vector3<f64> {
        Vector3::new(self.next(), self.next(), self.next())
    }
}

#[test]
fn the_map_is_the_exact_difference_to_first_order() {
    // Aircraft at 9 km climbing and turning, an hour after the frame was frozen, 600 km from the
    // site; the errors random, scaled by eps: km, m/s and mrad at eps = 1.
    let cases = [
        (45.0, 30.0, 3600.0, [50.0, 14.0, 9000.0], [240.0, -60.0, -3.0], [12.0, 4.0, 75.0]),
        (-33.9, 200.0, 600.0, [-30.0, 150.0, 500.0], [-20.0, 180.0, 1.0], [-25.0, -8.0, -100.0]),
        (70.0, 0.0, 7200.0, [75.0, 30.0, 11_000.0], [150.0, 150.0, 0.0], [3.0, 30.0, 170.0]),
    ];
    let mut numbers = Numbers(19);
    for (lat, az, t, [b, l, h], v_ned, rph) in cases {
        let frame = frame(lat, az);
        let position = Geodetic { latitude_rad: b * DEG, longitude_rad: l * DEG, height_m: h };
        let truth = aircraft(&frame, t, &position, &Vector3::from(v_ned), &(Vector3::from(rph) * DEG));
        let map = ned_map(&frame, t, &truth);
        for _ in 0..4 {
            let (dr, dv, phi) = (2000.0 * numbers.vector(), 2.0 * numbers.vector(), 3e-3 * numbers.vector());
            let mut residuals = Vec::new();
            for k in 0..4 {
                let eps = 0.5f64.powi(k);
                let sins = NavState {
                    r_m: truth.r_m + eps * dr,
                    v_m_s: truth.v_m_s + eps * dv,
                    a: rotation_exp(&(eps * phi)) * truth.a,
                };
                let exact = exact_errors(&frame, t, &truth, &sins);
                let linear = map * components(&(eps * dr), &(eps * dv), &(eps * phi));
                // Per group, relative to the size of the first-order errors at eps = 1.
                let scale = [2000.0, 2.0, 3e-3];
                let r: Vec<f64> =
                    (0..3).map(|g| (exact - linear).fixed_rows::<3>(3 * g).amax() / (eps * scale[g])).collect();
                if k == 0 {
                    // The level change matters: phi alone misses the attitude by first order.
                    let phi_alone = map * components(&Vector3::zeros(), &Vector3::zeros(), &phi);
                    let missed = (exact - phi_alone).fixed_rows::<3>(6).amax() / scale[2];
                    assert!(missed > 10.0 * r[2], "{lat}: without the level change {missed}, with it {}", r[2]);
                }
                residuals.push(r);
            }
            let ratios: Vec<Vec<f64>> =
                (1..4).map(|k| (0..3).map(|g| residuals[k - 1][g] / residuals[k][g] * 2.0).collect()).collect();
            eprintln!("{lat} deg: relative residuals at eps = 1 {:?}, ratios per halving {ratios:.3?}", residuals[0]);
            for g in 0..3 {
                // First order: the relative residual is O(eps), so the absolute one O(eps^2).
                assert!(residuals[0][g] < 5e-3, "{lat} group {g}: residual {:?}", residuals[0]);
                for k in 1..4 {
                    let ratio = residuals[k - 1][g] / residuals[k][g] * 2.0;
                    assert!(
                        (3.9..4.1).contains(&ratio),
                        "{lat} group {g}: absolute residual ratio {ratio} ({residuals:?})"
                    );
                }
            }
        }
    }
}

#[test]
fn zero_angles_at_a_site_are_level_with_the_heading_of_the_azimuth() {
    for az in [0.0, 30.0, 135.0, -100.0] {
        let frame = frame(45.0, az);
        let nominal = NavState { r_m: Vector3::zeros(), v_m_s: Vector3::zeros(), a: Matrix3::identity() };
        let level = LocalLevel::new(&frame, 0.0, &nominal);
        let expected = Vector3::new(0.0, 0.0, (az * DEG + PI).rem_euclid(2.0 * PI) - PI);
        assert!((level.roll_pitch_heading_rad - expected).amax() < 1e-14, "{az}: {}", level.roll_pitch_heading_rad);
        assert!(
            (level.position.latitude_rad - 45.0 * DEG).abs() < 1e-14 && (level.position.height_m - 100.0).abs() < 1e-8
        );
    }
}

/// Level at the site, heading north (azimuth 0: X north, Y up, Z east), at rest on the Earth.
fn at_rest(latitude_deg: f64) -> (LaunchFrame, NavState) {
    let frame = frame(latitude_deg, 0.0);
    let nominal =
        NavState { r_m: Vector3::zeros(), v_m_s: frame.earth_velocity_m_s(&Vector3::zeros()), a: Matrix3::identity() };
    (frame, nominal)
}

#[test]
fn a_pure_north_error_tilts_the_level_about_east_and_gives_the_pitch_error_it_implies() {
    // dN north of the truth, at rest with the Earth there (dV = omega_E x dR): the indicated
    // local level is the true one turned by -dN/(M + h) about east, so the level nose reads
    // dpitch = +dN/(M + h) (the nose stays along the true north, above the indicated horizon).
    let (frame, nominal) = at_rest(45.0);
    let dn = 1000.0;
    let dr = Vector3::new(dn, 0.0, 0.0);
    let x = ned_map(&frame, 0.0, &nominal) * components(&dr, &frame.earth_rate_rad_s.cross(&dr), &Vector3::zeros());
    let r_n = meridian_radius_m(45.0 * DEG) + 100.0;
    let expected = [dn, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, dn / r_n, 0.0];
    for (k, e) in expected.iter().enumerate() {
        // Rounding of m, m/s and rad at the sizes here.
        let tolerance = [1e-10, 1e-10, 1e-10, 1e-12, 1e-12, 1e-12, 1e-17, 1e-17, 1e-17][k];
        assert!((x[k] - e).abs() < tolerance, "{k}: {} against {e}", x[k]);
    }
    assert!(dn / r_n > 1.5e-4);
}

#[test]
fn a_pure_east_error_turns_the_heading_by_tan_latitude() {
    // dE east at 45 deg: the indicated level is turned by dE/(N + h) about north and by
    // -dE tan B/(N + h) about down. So the level body reads droll = -dE/(N + h) (its right wing
    // along the true east, above the indicated horizon) and dheading = +dE tan B/(N + h) (the
    // indicated north leans west toward the pole, so the nose reads east of it).
    let (frame, nominal) = at_rest(45.0);
    let de = 1000.0;
    let dr = Vector3::new(0.0, 0.0, de);
    let x = ned_map(&frame, 0.0, &nominal) * components(&dr, &frame.earth_rate_rad_s.cross(&dr), &Vector3::zeros());
    let r_e = prime_vertical_radius_m(45.0 * DEG) + 100.0;
    let tan = (45.0 * DEG).tan();
    let expected = [0.0, de, 0.0, 0.0, 0.0, 0.0, -de / r_e, 0.0, de * tan / r_e];
    for (k, e) in expected.iter().enumerate() {
        // Rounding of m, m/s and rad at the sizes here.
        let tolerance = [1e-10, 1e-10, 1e-10, 1e-12, 1e-12, 1e-12, 1e-17, 1e-17, 1e-17][k];
        assert!((x[k] - e).abs() < tolerance, "{k}: {} against {e}", x[k]);
    }
    // The same signs from the exact difference (first order: 1e-4 relative at 1 km).
    let sins =
        NavState { r_m: nominal.r_m + dr, v_m_s: nominal.v_m_s + frame.earth_rate_rad_s.cross(&dr), a: nominal.a };
    let exact = exact_errors(&frame, 0.0, &nominal, &sins);
    assert!((exact[8] - de * tan / r_e).abs() < 1e-3 * de * tan / r_e, "{}", exact[8]);
    assert!((exact[6] + de / r_e).abs() < 1e-3 * de / r_e, "{}", exact[6]);
}

#[test]
fn a_pure_heading_error_gives_no_roll_or_pitch_error() {
    let frame = frame(45.0, 30.0);
    let position = Geodetic { latitude_rad: 47.0 * DEG, longitude_rad: 12.0 * DEG, height_m: 8000.0 };
    let truth =
        aircraft(&frame, 900.0, &position, &Vector3::new(200.0, 50.0, -5.0), &(Vector3::new(20.0, 10.0, 30.0) * DEG));
    let level = LocalLevel::new(&frame, 900.0, &truth);
    let delta = 2e-3;
    // A rotation about the local down, in inertial axes.
    let phi = level.inertial_to_ned.transpose() * Vector3::new(0.0, 0.0, delta);
    let x = ned_map(&frame, 900.0, &truth) * components(&Vector3::zeros(), &Vector3::zeros(), &phi);
    assert!(x[6].abs() < 1e-17 && x[7].abs() < 1e-17, "droll {} dpitch {}", x[6], x[7]);
    assert!((x[8] - delta).abs() < 1e-17, "dheading {}", x[8]);
    assert!(x.fixed_rows::<6>(0).amax() == 0.0);
}

#[test]
fn the_heading_error_is_wrapped_to_the_half_open_interval() {
    let (frame, nominal) = at_rest(45.0);
    let level = LocalLevel::new(&frame, 0.0, &nominal);
    let errors_deg = [200.0, 180.0, -180.0, -190.0, 10.0, 540.0];
    let expected_deg = [-160.0, 180.0, 180.0, 170.0, 10.0, 180.0];
    let rows = errors_deg.iter().map(|d: &f64| {
        let phi = level.inertial_to_ned.transpose() * Vector3::new(0.0, 0.0, d * DEG);
        let mut c = [0.0; 12];
        c[9..].copy_from_slice(phi.as_slice());
        (nominal, c)
    });
    // One nominal for every row: the frame's rotation over these 5 s is part of the map, so take
    // the elapsed time as zero throughout by giving the same time to each row.
    let ned = NedErrors::new(&[0.0; 6], rows, &frame);
    for (i, e) in expected_deg.iter().enumerate() {
        let got = ned.row(i)[9];
        assert!((got - e).abs() < 1e-9, "{}: {got} against {e}", errors_deg[i]);
        assert!(got > -180.0 && got <= 180.0);
        assert!(ned.d_euler_rad[i].z > -PI && ned.d_euler_rad[i].z <= PI);
    }
    assert_eq!(ned.len(), 6);
}

#[test]
fn roll_and_heading_errors_are_refused_near_pitch_90_deg() {
    let frame = frame(45.0, 0.0);
    let position = Geodetic { latitude_rad: 45.0 * DEG, longitude_rad: 10.0 * DEG, height_m: 1000.0 };
    for (pitch_deg, refused) in [(89.5, true), (-89.5, true), (90.0, true), (88.9, false), (60.0, false)] {
        let truth = aircraft(
            &frame,
            0.0,
            &position,
            &Vector3::new(50.0, 0.0, -50.0),
            &(Vector3::new(0.0, pitch_deg, 0.0) * DEG),
        );
        let map = ned_map(&frame, 0.0, &truth);
        let finite = |row: usize| map.row(row).iter().all(|v| v.is_finite());
        assert_eq!((finite(6), finite(8)), (!refused, !refused), "{pitch_deg}");
        assert!(finite(7) && (0..6).all(finite), "{pitch_deg}");
        let ned = NedErrors::new(&[0.0], [(truth, [1e-3; 12])], &frame);
        assert_eq!(ned.warnings().len(), usize::from(refused), "{pitch_deg}: {:?}", ned.warnings());
        assert_eq!(ned.d_euler_rad[0].x.is_nan(), refused);
        if refused {
            assert!(ned.warnings()[0].contains("within 1 deg of +-90 deg at t = 0.0 s"), "{:?}", ned.warnings());
        }
    }
}

#[test]
fn the_csv_header_is_the_documented_one() {
    assert_eq!(
        NED_CSV_HEADER,
        [
            "t",
            "dnorth_m",
            "deast_m",
            "ddown_m",
            "dvn_m_s",
            "dve_m_s",
            "dvd_m_s",
            "droll_deg",
            "dpitch_deg",
            "dheading_deg"
        ]
    );
}

/// A level aircraft on the ground at the site, heading along the azimuth, with errors in every group.
fn pad(azimuth_deg: f64) -> Problem {
    let text = format!(
        "duration_s = 120.0\nstep_s = 0.1\noutput_every = 50\n\
         [launch]\nlatitude_deg = 52.0\nlongitude_deg = 10.0\nheight_m = 100.0\nazimuth_deg = {azimuth_deg}\n\
         [[flight.segment]]\nduration_s = 120.0\nhold = true\n\
         [initial_errors]\nposition_m = [30.0, -5.0, 20.0]\nvelocity_m_s = [0.1, 0.0, -0.2]\nattitude_deg = [0.05, 0.02, -0.03]\n\
         [accelerometer]\nbias_m_s2 = [1e-3, -2e-3, 5e-4]\n[gyro]\nbias_deg_h = [1.0, -0.5, 2.0]\n"
    );
    Scenario::from_toml_str(&text).unwrap().to_problem().unwrap()
}

#[test]
fn a_geodetic_flight_gives_its_history_in_the_local_level() {
    let mut problem = pad(60.0);
    assert!(!problem.geodetic_flight && problem.run_linear().unwrap().ned.is_none());
    problem.geodetic_flight = true;
    let frame = problem.launch.unwrap();
    for h in [problem.run_linear().unwrap(), problem.run_nonlinear().unwrap()] {
        let ned = h.ned.as_ref().expect("a geodetic flight has errors in the local level");
        assert_eq!(ned.t_s, h.t_s);
        assert!(h.len() > 2 && ned.len() == h.len());
        for i in 0..h.len() {
            // The rows are the map times the history's components, exactly.
            let x = ned_map(&frame, h.t_s[i] - h.t_s[0], &h.nominal_state(i))
                * SVector::<f64, 12>::from(h.error_components(i));
            let row = ned.row(i);
            for k in 0..9 {
                let v = if k < 6 { x[k] } else { x[k] / DEG };
                assert_eq!(row[k + 1], v, "row {i} column {}", NED_CSV_HEADER[k + 1]);
            }
            // On the pad, heading 60 deg, level, on the ground.
            let e = ned.euler_rad[i];
            assert!(e.x.abs() < 1e-9 && e.y.abs() < 1e-9 && (e.z - 60.0 * DEG).abs() < 1e-9, "{e}");
            assert!((ned.position[i].height_m - 100.0).abs() < 1e-6);
        }
        // The position error is the Earth-fixed one turned to north, east, down.
        let earth = h.earth.as_ref().unwrap();
        let last = h.len() - 1;
        let (d, e) = (ned.dr_ned_m[last], earth.dneu_m[last]);
        assert!((d - Vector3::new(e.x, e.y, -e.z)).amax() < 1e-9 * e.amax(), "{d} {e}");
    }
    // Not without a site, whatever the flag says.
    let mut plain = Problem::new(problem.flight.clone(), 10.0, 0.1);
    plain.geodetic_flight = true;
    assert!(plain.run_linear().unwrap().ned.is_none());
}

#[test]
fn the_csv_has_the_header_and_the_rows_in_degrees() {
    let mut problem = pad(0.0);
    problem.geodetic_flight = true;
    let h = problem.run_linear().unwrap();
    let ned = h.ned.unwrap();
    let mut out = Vec::new();
    ned.write_csv(&mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), NED_CSV_HEADER.join(","));
    let first: Vec<f64> = lines.next().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(first.len(), 10);
    assert_eq!(first[7], ned.d_euler_rad[0].x / DEG);
    assert_eq!(first[9], ned.d_euler_rad[0].z / DEG);
    assert_eq!(text.lines().count(), ned.len() + 1);
}
