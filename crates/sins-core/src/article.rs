//! The article's example (METHOD.md section 7), reconstructed: the embedded default scenario of
//! the command line and the figures the article publishes, to compare with.
//!
//! FIRST DRAFT: the flight below is a placeholder to be tuned (see the issue on the wheel).
use crate::scenario::{AccelerometerSpec, GyroSpec, Scenario};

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

/// The embedded default scenario: the reconstructed flight with the article's sensor table and
/// zero initial errors.
#[must_use]
pub fn article_example() -> Scenario {
    let (accelerometer, gyro) = article_sensors();
    let text = r#"
duration_s = 66.0
step_s = 0.01
output_every = 10
[initial]
attitude_deg = [0.0, 89.0, 0.0]
[flight]
[[flight.segment]]
duration_s = 66.0
accel_m_s2 = [30.0, 0.0, 0.0]
rate_deg_s = [0.0, 0.0, -1.5]
"#;
    let mut s = Scenario::from_toml_str(text).expect("the embedded scenario parses");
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

/// The article's figures computed from a run, in the order of [`PUBLISHED`]; `None` for an empty
/// history.
#[must_use]
pub fn compare(history: &crate::result::ErrorHistory) -> Option<Vec<FigureComparison>> {
    let last = history.len().checked_sub(1)?;
    let max_abs = |series: &[nalgebra::Vector3<f64>], c: usize| series.iter().map(|v| v[c].abs()).fold(0.0, f64::max);
    let (dr, r) = (history.dr_m[last], history.r_m[last]);
    let computed = [
        max_abs(&history.dv_m_s, 0),
        max_abs(&history.dr_m, 0),
        100.0 * dr.x.abs() / r.x.abs(),
        dr.z.abs(),
        100.0 * dr.z.abs() / r.z.abs(),
        history.dangles_rad[last].y.abs() / crate::units::DEG,
    ];
    Some(PUBLISHED.iter().zip(computed).map(|(p, c)| FigureComparison { published: *p, computed: c }).collect())
}
