//! A launch site on the rotating Earth (docs/METHOD.md section 9): the frame against closed forms of
//! the WGS84 ellipsoid, the vehicle held on the pad, the errors in the Earth-fixed frame, the sensor
//! increments, and the bad inputs.
use nalgebra::{Matrix3, Vector3};
use sins::analysis::{check, statistics, MonteCarloPlan, VarianceBudget};
use sins::flight::{Geodetic, LaunchSite};
use sins::model::dcm_from_angles;
use sins::model::{EARTH_RATE_RAD_S, WGS84_A_M, WGS84_E2, WGS84_F};
use sins::units::DEG;
use sins::{BodyInputs, ErrorHistory, Flight, Problem, Scenario, SinsError};
use std::fmt::Write;

/// A scenario held on the pad for `hold_s` at the site, then (when `climb_s > 0`) climbing
/// straight up at 15 m/s^2 specific force, with the given extra TOML (errors, gravity).
fn pad_scenario(latitude_deg: f64, azimuth_deg: f64, hold_s: f64, climb_s: f64, extra: &str) -> Scenario {
    let mut text = format!(
        "duration_s = {}\nstep_s = 0.1\noutput_every = 10\n{extra}\n\
         [launch]\nlatitude_deg = {latitude_deg}\nlongitude_deg = 10.0\nheight_m = 100.0\nazimuth_deg = {azimuth_deg}\n\
         [[flight.segment]]\nduration_s = {hold_s}\nhold = true\n",
        hold_s + climb_s
    );
    if climb_s > 0.0 {
        write!(text, "[[flight.segment]]\nduration_s = {climb_s}\naccel_m_s2 = [0.0, 15.0, 0.0]\n").unwrap();
    }
    Scenario::from_toml_str(&text).unwrap()
}

fn site(latitude_deg: f64, height_m: f64, azimuth_deg: f64) -> LaunchSite {
    LaunchSite::from_degrees(latitude_deg, 10.0, height_m, azimuth_deg).unwrap()
}

#[test]
fn frame_matches_the_ellipsoid_closed_forms() {
    let b_m = WGS84_A_M * (1.0 - WGS84_F);
    for (lat, az) in [(0.0, 0.0), (45.0, 30.0), (-33.9, 200.0), (62.0, 90.0), (90.0, 0.0), (-90.0, 135.0)] {
        let frame = site(lat, 0.0, az).frame();
        let m = frame.launch_to_ecef;
        assert!((m.transpose() * m - Matrix3::identity()).abs().max() < 1e-15, "{lat} {az}");
        assert!((m.determinant() - 1.0).abs() < 1e-15);
        // omega_E = Omega (cos B cos Az, sin B, -cos B sin Az).
        let (b, a) = (lat * DEG, az * DEG);
        let expected = EARTH_RATE_RAD_S * Vector3::new(b.cos() * a.cos(), b.sin(), -b.cos() * a.sin());
        assert!((frame.earth_rate_rad_s - expected).norm() < 1e-19, "{lat} {az}");
        // The centre lies below the site along the plumb line tilted by B - B_c toward the
        // equator, B_c the geocentric latitude (tan B_c = (1 - e^2) tan B on the ellipsoid).
        let geocentric = ((1.0 - WGS84_E2) * b.tan()).atan();
        let radius_m = WGS84_A_M * b_m
            / (b_m * b_m * geocentric.cos().powi(2) + WGS84_A_M.powi(2) * geocentric.sin().powi(2)).sqrt();
        let c = frame.earth_center_m;
        assert!((c.norm() - radius_m).abs() < 1e-7, "{lat}: |c| = {} against {radius_m}", c.norm());
        let tilt = (-c.y / c.norm()).clamp(-1.0, 1.0).acos();
        assert!((tilt - (b - geocentric).abs()).abs() < 1e-12, "{lat}: tilt {tilt}");
    }
    // Equator and poles: the plumb line passes through the centre, a and b away.
    assert!((site(0.0, 0.0, 0.0).frame().earth_center_m - Vector3::new(0.0, -WGS84_A_M, 0.0)).norm() < 1e-8);
    assert!((site(90.0, 0.0, 0.0).frame().earth_center_m - Vector3::new(0.0, -b_m, 0.0)).norm() < 1e-8);
}

#[test]
fn geodetic_coordinates_read_back() {
    let mut worst = (0.0_f64, 0.0_f64);
    for lat in (-6..=6).map(|k| f64::from(k) * 15.0) {
        for lon in (-4..=4).map(|k| f64::from(k) * 45.0) {
            for h in [-1000.0, 0.0, 1.0e4, 4.0e5, 3.6e7] {
                let g = Geodetic { latitude_rad: lat * DEG, longitude_rad: lon * DEG, height_m: h };
                let back = Geodetic::from_ecef(&g.to_ecef());
                worst.0 = worst.0.max((back.latitude_rad - g.latitude_rad).abs());
                worst.1 = worst.1.max((back.height_m - h).abs() / (1.0 + h.abs() * 1e-7));
                if lat.abs() < 90.0 {
                    let dl = (back.longitude_rad - g.longitude_rad + std::f64::consts::PI)
                        .rem_euclid(2.0 * std::f64::consts::PI)
                        - std::f64::consts::PI;
                    assert!(dl.abs() < 1e-15, "{lat} {lon} {h}");
                }
            }
        }
    }
    assert!(worst.0 < 1e-14, "latitude read back to {:e} rad", worst.0);
    assert!(worst.1 < 1e-8, "height read back to {:e} m", worst.1);
}

/// `C(t) (R(t) - c) + c`: the nominal position in the Earth-fixed launch frame, m.
fn earth_fixed(problem: &Problem, t_s: f64, r_m: &Vector3<f64>) -> Vector3<f64> {
    let frame = problem.launch.unwrap();
    frame.to_earth_fixed(t_s) * (r_m - frame.earth_center_m) + frame.earth_center_m
}

#[test]
fn vehicle_on_the_pad_at_45_deg_turns_with_the_earth() {
    for extra in ["", "[gravity]\nmodel = \"j2\""] {
        let problem = pad_scenario(45.0, 30.0, 600.0, 0.0, extra).to_problem().unwrap();
        let frame = problem.launch.unwrap();
        // On the pad at rest: the inertial velocity is the Earth's.
        let expected_v = EARTH_RATE_RAD_S
            * (sins::flight::prime_vertical_radius_m(45.0 * DEG) + 100.0)
            * (45.0 * DEG).cos()
            * Vector3::new((30.0 * DEG).sin(), 0.0, (30.0 * DEG).cos());
        assert!((problem.velocity_m_s - expected_v).norm() < 1e-10, "{}", problem.velocity_m_s);
        for h in [problem.run_linear().unwrap(), problem.run_nonlinear().unwrap()] {
            // No errors in, none out, on the rotating pad as anywhere.
            for v in h.dr_m.iter().chain(&h.dv_m_s).chain(&h.dangles_rad).chain(&h.phi_rad) {
                assert_eq!(*v, Vector3::zeros());
            }
            let (mut rate, mut stays, mut still) = (0.0_f64, 0.0_f64, 0.0_f64);
            for i in 0..h.len() {
                let a = dcm_from_angles(&h.angles_rad[i]);
                rate = rate.max((h.rate_rad_s[i] - a.transpose() * frame.earth_rate_rad_s).norm());
                let t = h.t_s[i];
                stays = stays.max(earth_fixed(&problem, t, &h.r_m[i]).norm());
                let relative_v = frame.to_earth_fixed(t) * (h.v_m_s[i] - frame.earth_velocity_m_s(&h.r_m[i]));
                still = still.max(relative_v.norm());
            }
            assert!(rate < 1e-12 * EARTH_RATE_RAD_S, "body rate off A^T omega_E by {rate:e} rad/s ({extra})");
            assert!(stays < 1e-7, "the pad moved {stays:e} m in the Earth-fixed frame ({extra})");
            assert!(still < 1e-9, "velocity relative to the Earth {still:e} m/s ({extra})");
        }
    }
}

#[test]
fn pad_specific_force_is_the_closed_form() {
    // Point mass: f = (mu/rho^2 - Omega^2 rho cos^2 B_c) up the radius
    //               + Omega^2 rho cos B_c sin B_c toward geocentric north,
    // resolved in the geodetic local level (tilted by B - B_c), then in the launch axes.
    let (lat, az, height) = (45.0 * DEG, 30.0 * DEG, 100.0);
    let problem = pad_scenario(45.0, 30.0, 60.0, 0.0, "[gravity]\nmodel = \"point_mass\"").to_problem().unwrap();
    let h = problem.run_linear().unwrap();
    let site_ecef = Geodetic { latitude_rad: lat, longitude_rad: 10.0 * DEG, height_m: height }.to_ecef();
    let rho = site_ecef.norm();
    let geocentric = site_ecef.z.atan2(site_ecef.x.hypot(site_ecef.y));
    let w2 = EARTH_RATE_RAD_S * EARTH_RATE_RAD_S;
    let f_radial = problem.gravity.mu_m3_s2 / (rho * rho) - w2 * rho * geocentric.cos().powi(2);
    let f_north_c = w2 * rho * geocentric.cos() * geocentric.sin();
    let tilt = lat - geocentric;
    let f_up = f_radial * tilt.cos() + f_north_c * tilt.sin();
    let f_north = -f_radial * tilt.sin() + f_north_c * tilt.cos();
    let expected = Vector3::new(f_north * az.cos(), f_up, -f_north * az.sin());
    let frame = problem.launch.unwrap();
    for (i, w) in h.accel_m_s2.iter().enumerate() {
        // The specific force in the Earth-fixed launch axes: C(t) A(t) W.
        let a = frame.to_earth_fixed(h.t_s[i]) * dcm_from_angles(&h.angles_rad[i]);
        let relative = (a * w - expected).norm() / expected.norm();
        assert!(relative < 1e-14, "at t = {}: {relative:e}", h.t_s[i]);
    }
    // About 9.80 m/s^2 at 45 deg, nearly all of it up.
    assert!((expected.norm() - 9.80).abs() < 0.02 && f_north.abs() < 0.02 * f_up);
}

#[test]
fn accelerometer_bias_on_the_pad_grows_as_its_closed_form() {
    // Along the pad's rest: dR'' = A(t) b + G dR with A(t) = exp(skew(omega_E t)) A0, A0 = I; to the
    // leading terms dR = b t^2/2 + omega_E x b t^3/6 + G b t^4/24, G = -(mu/rho^3) (I - 3 u u^T).
    let bias = [1e-3, 2e-3, -1.5e-3];
    let extra = format!("[accelerometer]\nbias_m_s2 = {bias:?}");
    let problem = pad_scenario(45.0, 30.0, 10.0, 0.0, &extra).to_problem().unwrap();
    let h = problem.run_linear().unwrap();
    let (t, b, w) = (10.0, Vector3::from(bias), problem.launch.unwrap().earth_rate_rad_s);
    let rho = problem.position_m - problem.gravity.earth_center_m;
    let u = rho.normalize();
    let g = -(problem.gravity.mu_m3_s2 / rho.norm().powi(3)) * (Matrix3::identity() - 3.0 * u * u.transpose());
    let expected = b * (t * t / 2.0) + w.cross(&b) * (t.powi(3) / 6.0) + g * b * (t.powi(4) / 24.0);
    let got = h.dr_m.last().unwrap();
    let relative = (got - expected).norm() / expected.norm();
    assert!(relative < 1e-7, "{got} against {expected}: {relative:e}");
}

fn climb(extra: &str) -> (Problem, ErrorHistory) {
    let extra = format!(
        "{extra}\n[initial_errors]\nposition_m = [3.0, -2.0, 5.0]\nvelocity_m_s = [0.01, 0.02, -0.01]\n\
         [gyro]\nbias_deg_h = [1.0, -2.0, 1.5]\n[accelerometer]\nbias_m_s2 = [1e-3, 2e-3, -1e-3]"
    );
    let mut scenario = pad_scenario(45.0, 30.0, 30.0, 90.0, &extra);
    scenario.output_every = 1;
    let problem = scenario.to_problem().unwrap();
    let h = problem.run_linear().unwrap();
    (problem, h)
}

#[test]
fn earth_fixed_errors_at_the_start_and_their_derivative() {
    let (_, h) = climb("");
    let e = h.earth.as_ref().expect("a launch-site run has Earth-fixed errors");
    assert_eq!(e.len(), h.len());
    // At t0 the frames coincide, and the local level at the site is the launch frame turned by
    // the azimuth about up: X = cos Az north + sin Az east, Z = cos Az east - sin Az north.
    assert_eq!(e.dr_m[0], h.dr_m[0]);
    let (dr, az) = (h.dr_m[0], 30.0 * DEG);
    let neu = Vector3::new(dr.x * az.cos() - dr.z * az.sin(), dr.x * az.sin() + dr.z * az.cos(), dr.y);
    assert!((e.dneu_m[0] - neu).norm() < 1e-12, "{} against {neu}", e.dneu_m[0]);
    // dv_e is the time derivative of dr_e (central differences, O(h^2), away from the lift-off at
    // 30 s where the acceleration error jumps).
    let mut worst = 0.0_f64;
    for i in (1..e.len() - 1).filter(|&i| (e.t_s[i] - 30.0).abs() > 0.15) {
        let slope = (e.dr_m[i + 1] - e.dr_m[i - 1]) / (e.t_s[i + 1] - e.t_s[i - 1]);
        worst = worst.max((slope - e.dv_m_s[i]).norm() / e.dv_m_s[i].norm().max(1e-3));
    }
    assert!(worst < 2e-5, "d(dr_e)/dt against dv_e: {worst:e}");
}

#[test]
fn latitude_longitude_and_height_errors_match_differences_of_geodetic_positions() {
    let (problem, h) = climb("");
    let frame = problem.launch.unwrap();
    let e = h.earth.as_ref().unwrap();
    let last = e.len() - 1;
    let f = e.final_errors().unwrap();
    // The vehicle and the SINS's position in ECEF, their geodetic coordinates differenced.
    let t = e.t_s[last] - e.t_s[0];
    let c = frame.to_earth_fixed(t);
    let ecef = |r: Vector3<f64>| {
        frame.site_ecef_m + frame.launch_to_ecef * (c * (r - frame.earth_center_m) + frame.earth_center_m)
    };
    let (truth, sins) =
        (Geodetic::from_ecef(&ecef(h.r_m[last])), Geodetic::from_ecef(&ecef(h.r_m[last] + h.dr_m[last])));
    let close = |a: f64, b: f64, what: &str| {
        assert!((a - b).abs() <= 1e-5 * b.abs(), "{what}: {a:e} against {b:e}");
    };
    close(f.latitude_error_rad, sins.latitude_rad - truth.latitude_rad, "latitude");
    close(f.longitude_error_rad.unwrap(), sins.longitude_rad - truth.longitude_rad, "longitude");
    close(f.height_error_m, sins.height_m - truth.height_m, "height");
    assert!((truth.latitude_rad - f.position.latitude_rad).abs() < 1e-15);
    assert_eq!([f.downrange_m, f.up_m, f.crossrange_m], [e.dr_m[last].x, e.dr_m[last].y, e.dr_m[last].z]);
    // Straight up from the pad at (15 - 9.8) m/s^2 for 90 s: still over the site, about 21 km up.
    assert!((f.position.latitude_rad - 45.0 * DEG).abs() < 1e-3 && (f.position.height_m - 21_000.0).abs() < 1_000.0);
}

#[test]
fn initial_velocity_is_relative_to_the_earth() {
    let text = "duration_s = 1.0\nstep_s = 0.1\n[launch]\nlatitude_deg = -20.0\nlongitude_deg = 0.0\n\
                azimuth_deg = 90.0\n[initial]\nvelocity_m_s = [0.0, 100.0, 0.0]\n\
                [[flight.segment]]\nduration_s = 1.0\n";
    let p = Scenario::from_toml_str(text).unwrap().to_problem().unwrap();
    // Due east: X points east; the pad moves east at Omega (N + h) cos B.
    let pad = EARTH_RATE_RAD_S * sins::flight::prime_vertical_radius_m(-20.0 * DEG) * (20.0 * DEG).cos();
    assert!((p.velocity_m_s - Vector3::new(pad, 100.0, 0.0)).norm() < 1e-10, "{}", p.velocity_m_s);
    // Without [launch] the velocity is inertial, as before.
    let plain = Scenario::from_toml_str(
        &text.replace("[launch]\nlatitude_deg = -20.0\nlongitude_deg = 0.0\nazimuth_deg = 90.0\n", ""),
    )
    .unwrap()
    .to_problem()
    .unwrap();
    assert_eq!(plain.velocity_m_s, Vector3::new(0.0, 100.0, 0.0));
    assert!(plain.launch.is_none() && plain.run_linear().unwrap().earth.is_none());
}

#[test]
fn sensor_increments_integrate_the_truth_over_each_step() {
    // A cubic in time is integrated exactly by Simpson's rule on the step's three times.
    let flight = Flight::from_fn(|t| BodyInputs {
        accel_m_s2: Vector3::new(t * t * t, 1.0 - t, 2.0),
        rate_rad_s: Vector3::new(0.01 * t * t, 0.0, -0.02),
    });
    let p = Problem::new(flight, 1.0, 0.1);
    let inc = p.sensor_increments().unwrap();
    assert_eq!(inc.t_s.len(), 10);
    for (k, (dv, dth)) in inc.dv_m_s.iter().zip(&inc.dtheta_rad).enumerate() {
        let (a, b) = (k as f64 * 0.1, inc.t_s[k]);
        let expected_dv = Vector3::new((b.powi(4) - a.powi(4)) / 4.0, (b - a) - (b * b - a * a) / 2.0, 2.0 * (b - a));
        let expected_dth = Vector3::new(0.01 * (b.powi(3) - a.powi(3)) / 3.0, 0.0, -0.02 * (b - a));
        assert!((dv - expected_dv).norm() < 1e-15 && (dth - expected_dth).norm() < 1e-17, "step {k}");
    }
    // Segments: the step across a boundary is split as the run splits it, so the increments add
    // up to each segment's input times its length.
    let text = "duration_s = 0.5\nstep_s = 0.2\n[[flight.segment]]\nduration_s = 0.25\naccel_m_s2 = [1.0, 0.0, 0.0]\n\
                [[flight.segment]]\nduration_s = 0.25\naccel_m_s2 = [3.0, 0.0, 0.0]\n";
    let inc = Scenario::from_toml_str(text).unwrap().to_problem().unwrap().sensor_increments().unwrap();
    assert_eq!(inc.t_s, vec![0.2, 0.25, 0.4, 0.5]);
    let total: f64 = inc.dv_m_s.iter().map(|v| v.x).sum();
    assert!((total - (0.25 + 0.75)).abs() < 1e-15, "{total}");
}

fn refused(text: &str) -> SinsError {
    match Scenario::from_toml_str(text).and_then(|s| s.to_problem()) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

#[test]
fn bad_launch_inputs_are_named() {
    let base = |launch: &str, rest: &str| {
        format!("duration_s = 1.0\nstep_s = 0.1\n{rest}\n[launch]\n{launch}\n[[flight.segment]]\nduration_s = 1.0\n")
    };
    let good = "latitude_deg = 45.0\nlongitude_deg = 0.0\nazimuth_deg = 0.0";
    let cases: Vec<(String, &str)> = vec![
        (
            base("latitude_deg = 91.0\nlongitude_deg = 0.0\nazimuth_deg = 0.0", ""),
            "launch.latitude_deg = 91.0 is invalid",
        ),
        (base("latitude_deg = -90.5\nlongitude_deg = 0.0\nazimuth_deg = 0.0", ""), "launch.latitude_deg"),
        (base("latitude_deg = nan\nlongitude_deg = 0.0\nazimuth_deg = 0.0", ""), "launch.latitude_deg is not finite"),
        (base("latitude_deg = 0.0\nlongitude_deg = inf\nazimuth_deg = 0.0", ""), "launch.longitude_deg is not finite"),
        (base(&format!("{good}\nheight_m = -7e6"), ""), "launch.height_m"),
        (base(good, "[gravity]\nearth_center_m = [0.0, -6371000.0, 0.0]"), "gravity.earth_center_m: [launch] sets"),
        (base(good, "[gravity]\nmodel = \"j2\"\npolar_axis = [0.0, 1.0, 0.0]"), "gravity.polar_axis: [launch] sets"),
        (base("latitude_deg = 45.0\nazimuth_deg = 0.0", ""), "longitude_deg"),
        (base(&format!("{good}\naltitude_m = 3.0"), ""), "altitude_m"),
    ];
    for (text, expected) in cases {
        let message = refused(&text).to_string();
        assert!(message.contains(expected), "{message:?} should name {expected:?}");
    }
    // Holds: only with a site, before the vehicle moves, with no inputs of their own, at rest.
    let hold = |launch: bool, segments: &str, initial: &str| {
        let site = if launch { format!("[launch]\n{good}\n") } else { String::new() };
        format!("duration_s = 2.0\nstep_s = 0.1\n{site}{initial}\n{segments}")
    };
    let moving = "[[flight.segment]]\nduration_s = 1.0\naccel_m_s2 = [0.0, 15.0, 0.0]\n";
    let held = "[[flight.segment]]\nduration_s = 1.0\nhold = true\n";
    for (text, expected) in [
        (hold(false, &format!("{held}{moving}"), ""), "flight.segment[0].hold: holding on the pad needs a [launch]"),
        (hold(true, &format!("{moving}{held}"), ""), "flight.segment[1].hold: the vehicle is on the pad only before"),
        (
            hold(
                true,
                &format!("{}{moving}", held.replace("hold = true", "hold = true\nrate_deg_s = [0.0, 1.0, 0.0]")),
                "",
            ),
            "flight.segment[0].hold: a hold segment's sensor truth is the pad's",
        ),
        (
            hold(true, &format!("{held}{moving}"), "[initial]\nvelocity_m_s = [1.0, 0.0, 0.0]"),
            "initial.velocity_m_s: a flight that starts with hold = true",
        ),
    ] {
        let message = refused(&text).to_string();
        assert!(message.contains(expected), "{message:?} should name {expected:?}");
    }
}

#[test]
fn launch_scenario_reads_back_as_written() {
    let s = pad_scenario(45.0, 30.0, 30.0, 10.0, "[gravity]\nmodel = \"j2\"");
    let again = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
    assert_eq!(again, s);
    let again = Scenario::from_json_str(&s.to_json_string().unwrap()).unwrap();
    assert_eq!(again, s);
    // J2's axis is the Earth's spin axis in the launch frame.
    let p = s.to_problem().unwrap();
    let sins::GravityModel::J2(term) = p.gravity.model else { panic!("j2 expected") };
    assert!((term.polar_axis - p.launch.unwrap().polar_axis()).norm() == 0.0);
}

#[test]
fn statistics_of_a_long_pad_hold_warn_where_their_spread_means_little() {
    // Two hours on the pad with tactical white noise: the vertical channel diverges (the gravity
    // gradient), and 3 sigma of |dR| passes 0.1 of the distance to the Earth's centre, the rule a
    // run warns by. The statistics, the variance budget and a 3-sigma check say so; an hour's
    // tenth does not.
    let noise =
        "[uncertainty]\ndistribution = \"normal\"\n[uncertainty.gyro]\nangle_random_walk_deg_rt_h = [0.1, 0.1, 0.1]\n\
                 [uncertainty.accelerometer]\nvelocity_random_walk_m_s_rt_h = [0.05, 0.05, 0.05]\n";
    let requirements = sins::analysis::Requirements::from_toml_str(
        "[[requirement]]\nquantity = \"dy\"\nat = \"end\"\nlimit = 1e9\nbasis = \"3sigma\"\n",
    )
    .unwrap();
    for (hold_s, warned) in [(7200.0, true), (360.0, false)] {
        let mut s = pad_scenario(45.0, 30.0, hold_s, 0.0, noise);
        s.step_s = 1.0;
        let stats = s.inputs().and_then(|i| statistics(&i, &MonteCarloPlan::new(0, 1, 0))).unwrap();
        let last = stats.covariance.sigma.len() - 1;
        let sigma = &stats.covariance.sigma[last];
        let dr = (sigma[0].powi(2) + sigma[1].powi(2) + sigma[2].powi(2)).sqrt();
        // The distance to the Earth's centre at the pad, from the ellipsoid (independent of the run).
        let site_ecef = Geodetic { latitude_rad: 45.0 * DEG, longitude_rad: 10.0 * DEG, height_m: 100.0 }.to_ecef();
        println!("hold {hold_s} s: 3 sigma |dR| = {:.4e} m = {:.3} of |R - c|", 3.0 * dr, 3.0 * dr / site_ecef.norm());
        assert_eq!(3.0 * dr / site_ecef.norm() > 0.1, warned, "the case is on the side of the rule it tests");
        let says = |w: &[String]| w.iter().any(|w| w.contains("position error |dR|") && w.contains("Earth's centre"));
        assert_eq!(says(&stats.warnings), warned, "statistics: {:?}", stats.warnings);
        let budget = s.inputs().and_then(|i| VarianceBudget::compute(&i, None)).unwrap();
        assert_eq!(says(&budget.warnings), warned, "variance budget: {:?}", budget.warnings);
        let verdict = s.inputs().and_then(|i| check(&i, &requirements)).unwrap();
        assert_eq!(says(&verdict.warnings), warned, "check: {:?}", verdict.warnings);
        // check.json carries them, and keeps its released form without any.
        assert_eq!(verdict.to_json_string().unwrap().contains("\"warnings\""), warned);
    }
}

/// One hour on the pad at 45 N, 30 E with a 1e-3 m/s^2 accelerometer bias on the north axis (body X
/// along the azimuth 0), read as the height error at the vehicle.
fn pad_hour_up_error_m(gravity: &str) -> f64 {
    let text = format!(
        "duration_s = 3600.0\nstep_s = 1.0\noutput_every = 3600\n{gravity}\n\
         [launch]\nlatitude_deg = 45.0\nlongitude_deg = 30.0\nheight_m = 0.0\nazimuth_deg = 0.0\n\
         [[flight.segment]]\nduration_s = 3600.0\nhold = true\n\
         [accelerometer]\nbias_m_s2 = [1e-3, 0.0, 0.0]\n"
    );
    let h = Scenario::from_toml_str(&text).unwrap().to_problem().unwrap().run_linear().unwrap();
    h.earth.unwrap().final_errors().unwrap().local_up_m
}

#[test]
fn a_site_without_a_gravity_model_is_j2_and_keeps_a_horizontal_bias_out_of_the_height() {
    let site = pad_scenario(45.0, 0.0, 10.0, 0.0, "").to_problem().unwrap();
    assert!(!site.gravity.is_point_mass(), "a [launch] site without [gravity] model is J2");
    let named = pad_scenario(45.0, 0.0, 10.0, 0.0, "[gravity]\nmodel = \"j2\"").to_problem().unwrap();
    assert_eq!(site.gravity, named.gravity);
    // The point mass pulls 0.19 deg off the site's up at 45 deg: the north bias leaks into the height
    // (the numbers: -209 m with the point mass, -15 m with J2, -11 m from an independent
    // local-level mechanization with normal gravity).
    let point_mass = pad_hour_up_error_m("[gravity]\nmodel = \"point_mass\"");
    let j2 = pad_hour_up_error_m("");
    assert!((point_mass + 209.0).abs() < 5.0, "point mass: {point_mass} m");
    assert!((j2 + 15.0).abs() < 2.0, "J2: {j2} m");
}
