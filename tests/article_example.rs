//! The reconstructed article example (`sins::article::article_example`, docs/METHOD.md section 7)
//! against the article's own numbers, stated here, not taken from the code under test.
use sins::units::DEG;
use sins::ErrorHistory;

/// The article's published figures (section "Пример"), in the order of `sins::article::compare`.
const ARTICLE_FIGURES: [(&str, f64); 6] = [
    ("max |dVx|", 18.0),      // m/s
    ("max |dx|", 350.0),      // m
    ("dx/x at end", 1.5),     // %
    ("|dz| at end", 25.0),    // m
    ("dz/z at end", 5.0),     // %
    ("|dtheta| at end", 1.0), // deg
];

/// The article's flight: 25 km of range along X, 450 m of lateral deviation along Z.
const ARTICLE_RANGE_M: f64 = 25_000.0;
const ARTICLE_LATERAL_M: f64 = 450.0;

/// The pitch program chosen for the reconstruction (module docs of `sins::article`): the
/// (duration s, pitch rate deg/s) of each segment, from pitch 89 deg.
const PITCH_PROGRAM: [(f64, f64); 4] = [(4.0, 0.0), (33.0, -2.7), (25.0, 0.0), (4.0, -2.75)];
const INITIAL_PITCH_DEG: f64 = 89.0;

fn linear() -> ErrorHistory {
    sins::article::article_example().to_problem().expect("valid").run_linear().expect("runs")
}

#[test]
fn the_flight_ends_at_the_articles_range_and_lateral_deviation() {
    let h = linear();
    let end = h.r_m[h.len() - 1];
    assert!((end.x / ARTICLE_RANGE_M - 1.0).abs() <= 0.10, "range {} m", end.x);
    assert!((end.z.abs() / ARTICLE_LATERAL_M - 1.0).abs() <= 0.10, "lateral deviation {} m", end.z);
    // The documented choice: the drift is to -Z (see the module docs: +Z would add the scale-factor
    // part of dz to the bias part).
    assert!(end.z < 0.0, "lateral deviation {} m, expected along -Z", end.z);
    assert!((h.t_s[h.len() - 1] - 66.0).abs() < 1e-9, "the flight lasts 66 s");
}

#[test]
fn every_published_figure_is_within_a_factor_of_one_and_a_half() {
    let figures = sins::article::compare(&linear()).expect("non-empty");
    assert_eq!(figures.len(), ARTICLE_FIGURES.len());
    for (f, (name, article)) in figures.iter().zip(ARTICLE_FIGURES) {
        assert_eq!(f.published.name, name);
        assert!((f.published.value - article).abs() < 1e-12, "{name}: published value {}", f.published.value);
        let ratio = f.computed / article;
        assert!(
            (1.0 / 1.5..=1.5).contains(&ratio),
            "{name}: computed {} vs article {article} (ratio {ratio})",
            f.computed
        );
    }
}

#[test]
fn every_published_figure_is_within_a_factor_of_one_and_a_quarter() {
    for (f, (name, article)) in sins::article::compare(&linear()).expect("non-empty").iter().zip(ARTICLE_FIGURES) {
        let ratio = f.computed / article;
        assert!(
            (1.0 / 1.25..=1.25).contains(&ratio),
            "{name}: computed {} vs article {article} (ratio {ratio})",
            f.computed
        );
    }
}

#[test]
fn the_end_pitch_is_the_integrated_program_and_the_linear_error_matches_the_exact_one() {
    let problem = sins::article::article_example().to_problem().expect("valid");
    let (lin, exact) = (problem.run_linear().expect("runs"), problem.run_nonlinear().expect("runs"));
    let last = lin.len() - 1;

    // The flight pitches about a fixed axis (no yaw, no roll), so the pitch is the integral of omega_z.
    let expected_pitch_deg = INITIAL_PITCH_DEG + PITCH_PROGRAM.iter().map(|(d, r)| d * r).sum::<f64>();
    assert!((expected_pitch_deg - -11.1).abs() < 1e-12);
    let angles = lin.angles_rad[last] / DEG;
    assert!(
        (angles.y - expected_pitch_deg).abs() < 1e-6,
        "end pitch {} deg, program {expected_pitch_deg} deg",
        angles.y
    );
    assert!(angles.x.abs() < 1e-9 && angles.z.abs() < 1e-9, "yaw and roll stay zero: {angles:?}");

    let close = |name: &str, l: f64, e: f64| assert!((l - e).abs() <= 0.02 * e.abs(), "{name}: linear {l}, exact {e}");
    close("dx", lin.dr_m[last].x, exact.dr_m[last].x);
    close("dz", lin.dr_m[last].z, exact.dr_m[last].z);
    close("dtheta", lin.dangles_rad[last].y, exact.dangles_rad[last].y);
    // A 1 % gyro scale error over a turn of about 100 deg: a pitch error of about -1 deg.
    assert!((lin.dangles_rad[last].y / DEG + 1.0).abs() < 0.05, "dtheta {} deg", lin.dangles_rad[last].y / DEG);
}

#[test]
fn the_body_axis_stays_near_the_velocity() {
    // A plausible (coordinated) flight: after the first second, when the velocity is defined, the
    // angle between the body X axis and the velocity stays within 5 deg.
    let h = linear();
    for i in (0..h.len()).filter(|&i| h.t_s[i] >= 1.0) {
        let (yaw, pitch) = (h.angles_rad[i].x, h.angles_rad[i].y);
        let body_x = nalgebra::Vector3::new(pitch.cos() * yaw.cos(), pitch.sin(), -pitch.cos() * yaw.sin());
        let v = h.v_m_s[i];
        let angle_deg = (body_x.dot(&v) / v.norm()).clamp(-1.0, 1.0).acos() / DEG;
        assert!(angle_deg < 5.0, "t = {} s: body axis {angle_deg} deg off the velocity", h.t_s[i]);
    }
}
