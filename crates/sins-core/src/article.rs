//! The article's example (docs/METHOD.md section 7), reconstructed: the embedded default scenario of
//! the command line and the figures the article publishes, to compare with.
//!
//! The article gives its flight only as plots (Fig. 3-6: body-axis apparent acceleration and rate,
//! the trajectory in the XY and XZ planes) and reports a range of 25 km along `X_u`, a lateral
//! deviation of 450 m along `Z_u` and a pitch turn over the flight. [`article_example`] is a flight
//! built to match that description, not a digitisation of the plots.
//!
//! # The vehicle
//!
//! A solid-rocket tactical missile launched near-vertically (pitch 89 deg: 90 is the singularity of
//! the angle set), with a dual-pulse motor: pulse 1 is a boost-sustain grain (a short boost, then a
//! low sustain thrust through the pitch-over climb), pulse 2 fires for a level dash, and the flight
//! ends in an unpowered terminal dive. `W` is the apparent acceleration, (thrust - drag) / mass plus
//! the aerodynamic normal and side forces over mass, in body axes; `omega` is the body rate. The
//! body axis stays within 5 deg of the velocity after the first second (a coordinated flight: the
//! normal accelerations `W_y` are those that turn the velocity with the body).
//!
//! Frame: launch-centred inertial, Y up, X downrange, the Earth's centre at (0, -6 371 000, 0) m
//! (the scenario's gravity default); start at the origin at rest, yaw 0, pitch 89 deg, roll 0;
//! 66 s in RK4 steps of 0.01 s, every 10th step kept. The segments ([`ARTICLE_FLIGHT_TOML`]):
//!
//! | # | time, s | `W`, m/s^2 (body X, Y, Z) | `omega_z`, deg/s | pitch, deg | meaning |
//! |---|---|---|---|---|---|
//! | 1 | 0-4   | (40, 0, 0)         | 0     | 89         | boost off the launcher, about 4 g: 121 m/s at 241 m |
//! | 2 | 4-37  | (12, -3, -0.24)    | -2.7  | 89 -> -0.1 | sustain, pitch-over climb (a gravity turn helped by a small normal force) to 3.4 km; 321 m/s |
//! | 3 | 37-62 | (28, 10, -0.24)    | 0     | -0.1       | pulse 2: level dash at about 3 km, lift = weight; 1020 m/s at burnout |
//! | 4 | 62-66 | (-20, -25, -0.24)  | -2.75 | -0.1 -> -11.1 | burnout: drag of 2 g and a 2.5 g push-over into the dive |
//!
//! The pitch program turns the missile by 100.1 deg (89 -> -11.1 deg): a 1 % gyro scale error alone
//! then gives the article's 1 deg of pitch error. The lateral deviation comes from a small constant
//! side force `W_z = -0.24 m/s^2` after the boost (a steady sideslip of a fraction of a degree, e.g.
//! from a crosswind or a trim asymmetry); the body does not yaw or roll, so the pitch program is a
//! pure rotation about Z and the nominal pitch at the end is exactly 89 deg plus the integrated
//! `omega_z`. End state: R = (25 174, 2 679, -461) m, 942 m/s, flight-path angle -8.8 deg.
//!
//! # Choices the article leaves open
//!
//! - Error signs: the article's table gives magnitudes; every error is taken positive on every axis
//!   ([`article_sensors`]), with zero initial errors, as the article states.
//! - Side of the lateral drift: -Z. The lateral error has a part that does not depend on the side:
//!   the accelerometer bias along body Z (which stays along `Z_u`) gives +21.8 m, the accelerometer
//!   non-orthogonality (`phi5 W_x`) +11.7 m, the gyro non-orthogonality +2.6 m, the gyro bias -5.2 m:
//!   +30.8 m in all. The scale-factor part follows the drift: k z = -4.6 m for z = -461 m. Drifting
//!   to -Z the two partly cancel: dz = +26.4 m, dz/z = 5.7 % (the article: 25 m, 5 %). Drifting to
//!   +Z they add: dz = +35.6 m, dz/z = 7.7 % (ratio 1.54, outside a factor 1.5).
//!
//! # The figures (linear model (8), measured with this flight)
//!
//! | figure | article | computed | ratio |
//! |---|---|---|---|
//! | max abs dVx     | 18 m/s  | 15.17 m/s (at 62 s, burnout) | 0.84 |
//! | max abs dx      | 350 m   | 357.4 m (at the end)         | 1.02 |
//! | dx/x at end     | 1.5 %   | 1.42 %                       | 0.95 |
//! | abs dz at end   | 25 m    | 26.4 m                       | 1.06 |
//! | dz/z at end     | 5 %     | 5.72 %                       | 1.14 |
//! | abs dtheta at end | 1 deg | 0.984 deg (dtheta = -0.984)  | 0.98 |
//!
//! Where dx comes from: the accelerometer scale factors 252 m (1 % of the range), the gyro scale
//! factors 100 m (the growing pitch error tilts the lift that holds the weight in the dash), the
//! rest under 10 m. The exact (nonlinear) error agrees with the linear one to 0.5 % on dx, dz and
//! dtheta. The article's dVx is the one figure this flight does not reach closely: its 18 m/s with
//! only 350 m of dx asks for a horizontal velocity that grows late and fast; a harder, shorter dive
//! raises dVx a little at the cost of a less plausible flight.
use crate::io::{AccelerometerSpec, GyroSpec, Scenario};

/// One published figure of the article's example.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PublishedFigure {
    /// Short name, as printed by `sins example`.
    pub name: &'static str,
    /// The article's value.
    pub value: f64,
    /// Its unit.
    pub unit: &'static str,
}

/// The figures the article reports for its example (section "Пример"): maxima of |dVx| and |dx|,
/// dx/x at the end, |dz| and dz/z at the end, |dtheta| at the end.
pub const PUBLISHED: [PublishedFigure; 6] = [
    PublishedFigure { name: "max |dVx|", value: 18.0, unit: "m/s" },
    PublishedFigure { name: "max |dx|", value: 350.0, unit: "m" },
    PublishedFigure { name: "dx/x at end", value: 1.5, unit: "%" },
    PublishedFigure { name: "|dz| at end", value: 25.0, unit: "m" },
    PublishedFigure { name: "dz/z at end", value: 5.0, unit: "%" },
    PublishedFigure { name: "|dtheta| at end", value: 1.0, unit: "deg" },
];

/// The article's sensor table, the same on every axis, all errors taken positive.
#[must_use]
pub fn article_sensors() -> (AccelerometerSpec, GyroSpec) {
    (
        AccelerometerSpec { bias_m_s2: [0.01; 3], scale: [0.01; 3], nonorthogonality_arcmin: [1.0; 6] },
        GyroSpec { bias_deg_h: [1.0; 3], scale: [0.01; 3], nonorthogonality_arcmin: [1.0; 6] },
    )
}

/// The reconstructed flight as scenario TOML (run settings, initial state, segments), without the
/// sensor sections, which [`article_example`] fills from [`article_sensors`].
pub const ARTICLE_FLIGHT_TOML: &str = r"duration_s = 66.0
step_s = 0.01
output_every = 10

[initial]
attitude_deg = [0.0, 89.0, 0.0]   # yaw, pitch, roll: near-vertical launch, at rest at the origin

# 1. Boost off the launcher, about 4 g, no rotation.
[[flight.segment]]
duration_s = 4.0
accel_m_s2 = [40.0, 0.0, 0.0]
rate_deg_s = [0.0, 0.0, 0.0]

# 2. Sustain: pitch-over climb from 89 to -0.1 deg; a small normal force helps gravity turn the
#    velocity; a small side force drifts the missile to -Z.
[[flight.segment]]
duration_s = 33.0
accel_m_s2 = [12.0, -3.0, -0.24]
rate_deg_s = [0.0, 0.0, -2.7]

# 3. Second motor pulse: level dash, lift = weight.
[[flight.segment]]
duration_s = 25.0
accel_m_s2 = [28.0, 10.0, -0.24]
rate_deg_s = [0.0, 0.0, 0.0]

# 4. Burnout: drag and a push-over into the terminal dive, pitch to -11.1 deg.
[[flight.segment]]
duration_s = 4.0
accel_m_s2 = [-20.0, -25.0, -0.24]
rate_deg_s = [0.0, 0.0, -2.75]
";

/// The embedded default scenario: the reconstructed flight ([`ARTICLE_FLIGHT_TOML`], see the module
/// documentation) with the article's sensor table and zero initial errors.
///
/// # Panics
/// Never: the embedded TOML is fixed and parses (a unit test checks it).
#[must_use]
pub fn article_example() -> Scenario {
    let (accelerometer, gyro) = article_sensors();
    let mut s = Scenario::from_toml_str(ARTICLE_FLIGHT_TOML).expect("the embedded scenario parses");
    s.accelerometer = accelerometer;
    s.gyro = gyro;
    s
}

/// One of the article's figures beside the same figure of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureComparison {
    /// The published figure.
    pub published: PublishedFigure,
    /// The same figure computed from a run, in the same unit.
    pub computed: f64,
}

impl FigureComparison {
    /// `computed / published`.
    #[must_use]
    pub fn ratio(&self) -> f64 {
        self.computed / self.published.value
    }
}

/// The article's figures computed from a run, in the order of [`PUBLISHED`] (maxima over every
/// step of the run); `None` for an empty history.
#[must_use]
pub fn compare(history: &crate::run::ErrorHistory) -> Option<Vec<FigureComparison>> {
    let last = history.len().checked_sub(1)?;
    let (dr, r) = (history.dr_m[last], history.r_m[last]);
    // The maxima over every RK4 step, not over the output rows that `output_every` keeps.
    let computed = [
        history.max_abs[3],
        history.max_abs[0],
        100.0 * dr.x.abs() / r.x.abs(),
        dr.z.abs(),
        100.0 * dr.z.abs() / r.z.abs(),
        history.dangles_rad[last].y.abs() / crate::units::DEG,
    ];
    Some(PUBLISHED.iter().zip(computed).map(|(p, c)| FigureComparison { published: *p, computed: c }).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_scenario_is_valid_and_carries_the_sensor_table() {
        let s = article_example();
        assert_eq!((s.accelerometer.clone(), s.gyro.clone()), article_sensors());
        assert_eq!(s.flight.segment.as_ref().map(Vec::len), Some(4));
        let p = s.to_problem().expect("valid");
        assert!(p.warnings().is_empty(), "{:?}", p.warnings());
    }
}
