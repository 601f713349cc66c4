//! The nominal flight: the body-frame apparent acceleration `W(t)` and absolute angular rate
//! `omega(t)` that ideal sensors would measure (the article's Fig. 3 and 4).
//!
//! RK4 needs the inputs at `t`, `t + h/2` and `t + h` of every step; [`Flight::step_inputs`]
//! returns the three at once and keeps a cursor into the data, so that a long table is walked, never
//! searched from its start.
use crate::error::{finite, Result, SinsError};
use crate::flight::TrajectoryFlight;
use crate::model::BodyInputs;
use nalgebra::Vector3;
use std::fmt;
use std::sync::Arc;

/// One sample of a tabulated flight with the slopes to the next sample precomputed, so that
/// interpolation is one multiply-add per component and no division.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Knot {
    t_s: f64,
    inputs: BodyInputs,
    accel_slope: Vector3<f64>,
    rate_slope: Vector3<f64>,
}

/// Samples `(t, W, omega)`, linearly interpolated. A query at a sample time returns that sample
/// exactly, so samples spaced h/2 on the RK4 grid are used without interpolation error.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightTable {
    /// Shared, so that cloning a problem for each row of a batch does not copy the table.
    knots: Arc<[Knot]>,
}

impl FlightTable {
    /// Builds a table, checking: at least two samples, equal lengths, finite values, strictly
    /// increasing time.
    pub fn new(t_s: &[f64], accel_m_s2: &[[f64; 3]], rate_rad_s: &[[f64; 3]]) -> Result<Self> {
        if t_s.len() < 2 {
            return Err(SinsError::TooFewSamples { count: t_s.len() });
        }
        for (field, len) in [("flight.accel_m_s2", accel_m_s2.len()), ("flight.rate_rad_s", rate_rad_s.len())] {
            if len != t_s.len() {
                return Err(SinsError::LengthMismatch { field: field.into(), expected: t_s.len(), found: len });
            }
        }
        for (row, ((t, a), w)) in t_s.iter().zip(accel_m_s2).zip(rate_rad_s).enumerate() {
            finite(|| format!("flight.t_s[{row}]"), *t)?;
            for c in 0..3 {
                finite(|| format!("flight.accel_m_s2[{row}][{c}]"), a[c])?;
                finite(|| format!("flight.rate_rad_s[{row}][{c}]"), w[c])?;
            }
            if row > 0 && *t <= t_s[row - 1] {
                return Err(SinsError::TimeNotIncreasing { row, t_s: *t, previous_s: t_s[row - 1] });
            }
        }
        let inputs: Vec<BodyInputs> = accel_m_s2
            .iter()
            .zip(rate_rad_s)
            .map(|(a, w)| BodyInputs { accel_m_s2: Vector3::from(*a), rate_rad_s: Vector3::from(*w) })
            .collect();
        let knots: Arc<[Knot]> = (0..t_s.len())
            .map(|i| {
                let (accel_slope, rate_slope) = if i + 1 < t_s.len() {
                    let dt = t_s[i + 1] - t_s[i];
                    (
                        (inputs[i + 1].accel_m_s2 - inputs[i].accel_m_s2) / dt,
                        (inputs[i + 1].rate_rad_s - inputs[i].rate_rad_s) / dt,
                    )
                } else {
                    (Vector3::zeros(), Vector3::zeros())
                };
                Knot { t_s: t_s[i], inputs: inputs[i], accel_slope, rate_slope }
            })
            .collect();
        // Samples too close for the change between them (1e-320 s apart, say) overflow the slope.
        if let Some(row) = knots.iter().position(|k| !(k.accel_slope.sum() + k.rate_slope.sum()).is_finite()) {
            return Err(SinsError::SamplesTooClose { index: row, dt_s: t_s[row + 1] - t_s[row] });
        }
        Ok(Self { knots })
    }

    /// Number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.knots.len()
    }

    /// Always false: a table has at least two samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The interpolated inputs at `t_s`; `cursor` is the index of the interval used last and is
    /// moved (forward or back) to the interval holding `t_s`.
    // Inlined into `Flight::step_inputs` (three calls a step): left as a call by the compiler, it
    // cost 41 of the 1118 instructions of a tabulated bench step (callgrind).
    #[allow(clippy::inline_always)]
    #[inline(always)]
    fn at(&self, cursor: &mut usize, t_s: f64) -> BodyInputs {
        let last = self.knots.len() - 1;
        let mut i = (*cursor).min(last);
        while i < last && t_s >= self.knots[i + 1].t_s {
            i += 1;
        }
        while i > 0 && t_s < self.knots[i].t_s {
            i -= 1;
        }
        *cursor = i;
        let k = &self.knots[i];
        // At or past the last sample the slope is zero: the last sample is held (the duration check
        // allows only rounding-sized overshoot).
        let dt = t_s - k.t_s;
        BodyInputs {
            accel_m_s2: k.inputs.accel_m_s2 + dt * k.accel_slope,
            rate_rad_s: k.inputs.rate_rad_s + dt * k.rate_slope,
        }
    }
}

/// One piece of a piecewise-constant flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Length of the piece, s (> 0).
    pub duration_s: f64,
    /// Constant inputs over the piece.
    pub inputs: BodyInputs,
}

/// Consecutive segments from t = 0, each with constant `W` and `omega`.
#[derive(Debug, Clone, PartialEq)]
pub struct Segments {
    /// End time of each segment, s.
    ends_s: Vec<f64>,
    inputs: Vec<BodyInputs>,
}

impl Segments {
    /// Builds the segments, checking that there is at least one, with finite values and
    /// positive durations.
    pub fn new(segments: &[Segment]) -> Result<Self> {
        if segments.is_empty() {
            return Err(SinsError::Invalid { field: "flight.segment".into(), reason: "no segments given".into() });
        }
        let mut ends_s = Vec::with_capacity(segments.len());
        let mut end = 0.0;
        for (i, s) in segments.iter().enumerate() {
            let d = finite(|| format!("flight.segment[{i}].duration_s"), s.duration_s)?;
            if d <= 0.0 {
                return Err(SinsError::OutOfRange {
                    field: format!("flight.segment[{i}].duration_s"),
                    value: d,
                    reason: "must be > 0".into(),
                });
            }
            for c in 0..3 {
                finite(|| format!("flight.segment[{i}].accel_m_s2[{c}]"), s.inputs.accel_m_s2[c])?;
                finite(|| format!("flight.segment[{i}].rate[{c}]"), s.inputs.rate_rad_s[c])?;
            }
            end += d;
            ends_s.push(end);
        }
        Ok(Self { ends_s, inputs: segments.iter().map(|s| s.inputs).collect() })
    }

    /// The segment holding `t_s`. A time on a boundary (to rounding) belongs to the segment before
    /// it when `left` is set (the end of an RK4 step) and to the one after it otherwise, so that a
    /// step that ends or starts on a boundary sees only one segment.
    #[inline]
    fn at(&self, cursor: &mut usize, t_s: f64, left: bool) -> BodyInputs {
        let last = self.ends_s.len() - 1;
        let tolerance = 1e-9 * t_s.abs().max(1.0);
        let belongs_later = |end: f64| if left { t_s > end + tolerance } else { t_s >= end - tolerance };
        let mut i = (*cursor).min(last);
        while i < last && belongs_later(self.ends_s[i]) {
            i += 1;
        }
        while i > 0 && !belongs_later(self.ends_s[i - 1]) {
            i -= 1;
        }
        *cursor = i;
        self.inputs[i]
    }
}

impl Segments {
    /// The first segment boundary strictly inside `(from_s, to_s)`, beyond the rounding tolerance of
    /// [`Segments::at`]; `cursor` only moves forward. The flight's end is not a boundary inside it.
    #[inline]
    fn boundary_within(&self, cursor: &mut usize, from_s: f64, to_s: f64) -> Option<f64> {
        let tolerance = |t: f64| 1e-9 * t.abs().max(1.0);
        let inner = self.ends_s.len() - 1;
        let mut i = *cursor;
        while i < inner && self.ends_s[i] <= from_s + tolerance(from_s) {
            i += 1;
        }
        *cursor = i;
        (i < inner && self.ends_s[i] < to_s - tolerance(to_s)).then(|| self.ends_s[i])
    }
}

/// A user function of time, for flights given in closed form.
pub type InputFunction = Arc<dyn Fn(f64) -> BodyInputs + Send + Sync>;

/// The nominal flight, in one of four forms.
#[derive(Clone)]
pub enum Flight {
    /// Tabulated samples, linearly interpolated; time starts at the first sample.
    Table(FlightTable),
    /// Piecewise-constant segments from t = 0.
    Segments(Segments),
    /// Any function of time, from t = 0; it must return finite values.
    Function(InputFunction),
    /// Position and attitude samples fitted with smooth curves, the inputs derived from them
    /// (docs/METHOD.md section 9); time starts at the first sample.
    Trajectory(TrajectoryFlight),
}

impl fmt::Debug for Flight {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Table(t) => write!(f, "Flight::Table({} samples)", t.len()),
            Self::Segments(s) => write!(f, "Flight::Segments({} segments)", s.ends_s.len()),
            Self::Function(_) => write!(f, "Flight::Function"),
            Self::Trajectory(t) => write!(f, "Flight::Trajectory({} samples)", t.trajectory.len()),
        }
    }
}

impl Flight {
    /// A flight from a closure.
    pub fn from_fn(f: impl Fn(f64) -> BodyInputs + Send + Sync + 'static) -> Self {
        Self::Function(Arc::new(f))
    }

    /// Time of the flight's first sample, s.
    #[must_use]
    pub fn start_s(&self) -> f64 {
        match self {
            Self::Table(t) => t.knots[0].t_s,
            Self::Trajectory(t) => t.trajectory.start_s(),
            Self::Segments(_) | Self::Function(_) => 0.0,
        }
    }

    /// Time of its last sample, s (infinite for a function).
    #[must_use]
    pub fn end_s(&self) -> f64 {
        match self {
            Self::Table(t) => t.knots[t.knots.len() - 1].t_s,
            Self::Segments(s) => s.ends_s[s.ends_s.len() - 1],
            Self::Function(_) => f64::INFINITY,
            Self::Trajectory(t) => t.trajectory.end_s(),
        }
    }

    /// The inputs at one instant (a fresh cursor: for plotting and checks, not the inner loop).
    #[must_use]
    pub fn sample(&self, t_s: f64) -> BodyInputs {
        let mut cursor = 0;
        match self {
            Self::Table(t) => t.at(&mut cursor, t_s),
            Self::Segments(s) => s.at(&mut cursor, t_s, false),
            Self::Function(f) => f(t_s),
            Self::Trajectory(t) => t.inputs(&mut cursor, t_s),
        }
    }

    /// The first jump of the inputs strictly inside `(from_s, to_s)`: a segment boundary. A step
    /// must end there, since RK4 across a jump is first order. A table has none (its linear
    /// interpolation is continuous; its kinks, where samples fall inside a step, lower the order to
    /// two at worst, and samples on the step's times and midpoints cost nothing); a function's are
    /// unknown. A trajectory's fitted inputs are continuous.
    #[inline]
    pub fn discontinuity_within(&self, cursor: &mut usize, from_s: f64, to_s: f64) -> Option<f64> {
        match self {
            Self::Segments(s) => s.boundary_within(cursor, from_s, to_s),
            Self::Table(_) | Self::Function(_) | Self::Trajectory(_) => None,
        }
    }

    /// The inputs at the RK4 times `t`, `t + h/2`, `t + h` of the step starting at `t_s`.
    #[inline]
    pub fn step_inputs(&self, cursor: &mut usize, t_s: f64, h_s: f64) -> [BodyInputs; 3] {
        let (t_mid, t_end) = (t_s + 0.5 * h_s, t_s + h_s);
        match self {
            Self::Table(t) => [t.at(cursor, t_s), t.at(cursor, t_mid), t.at(cursor, t_end)],
            Self::Segments(s) => [s.at(cursor, t_s, false), s.at(cursor, t_mid, false), s.at(cursor, t_end, true)],
            Self::Function(f) => [f(t_s), f(t_mid), f(t_end)],
            Self::Trajectory(t) => [t.inputs(cursor, t_s), t.inputs(cursor, t_mid), t.inputs(cursor, t_end)],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> FlightTable {
        let t = [0.0, 0.5, 1.5, 3.0];
        let a = [[0.0, 1.0, 2.0], [1.0, 1.0, 2.0], [3.0, 0.0, 2.0], [3.0, -3.0, 2.0]];
        let w = [[0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [0.3, 0.0, 0.0], [0.4, 0.0, 0.0]];
        FlightTable::new(&t, &a, &w).unwrap()
    }

    #[test]
    fn sample_times_give_samples_exactly_and_between_is_linear() {
        let f = table();
        let mut c = 0;
        assert_eq!(f.at(&mut c, 1.5).accel_m_s2, Vector3::new(3.0, 0.0, 2.0));
        assert_eq!(f.at(&mut c, 3.0).rate_rad_s.x, 0.4);
        assert_eq!(f.at(&mut c, 0.0).accel_m_s2.x, 0.0);
        let mid = f.at(&mut c, 1.0);
        assert!((mid.accel_m_s2.x - 2.0).abs() < 1e-15 && (mid.accel_m_s2.y - 0.5).abs() < 1e-15);
        assert!((f.at(&mut c, 2.25).rate_rad_s.x - 0.35).abs() < 1e-15);
    }

    #[test]
    fn cursor_moves_both_ways_and_matches_a_fresh_search() {
        let f = table();
        let mut c = 0;
        for &t in &[2.9, 0.1, 1.6, 0.5, 2.0, 0.0, 3.0, 1.0] {
            let mut fresh = 0;
            assert_eq!(f.at(&mut c, t), f.at(&mut fresh, t), "t = {t}");
        }
    }

    #[test]
    fn segment_boundaries_belong_to_the_step_that_touches_them() {
        let s = Segments::new(&[
            Segment { duration_s: 1.0, inputs: BodyInputs { accel_m_s2: Vector3::x(), rate_rad_s: Vector3::zeros() } },
            Segment { duration_s: 2.0, inputs: BodyInputs { accel_m_s2: Vector3::y(), rate_rad_s: Vector3::zeros() } },
        ])
        .unwrap();
        let flight = Flight::Segments(s);
        let mut c = 0;
        let [a, b, e] = flight.step_inputs(&mut c, 0.5, 0.5);
        assert_eq!([a.accel_m_s2, b.accel_m_s2, e.accel_m_s2], [Vector3::x(); 3]);
        let [a, b, e] = flight.step_inputs(&mut c, 1.0, 0.5);
        assert_eq!([a.accel_m_s2, b.accel_m_s2, e.accel_m_s2], [Vector3::y(); 3]);
        assert_eq!(flight.end_s(), 3.0);
    }

    #[test]
    fn bad_tables_are_refused_with_the_row() {
        let a = [[0.0; 3]; 3];
        assert_eq!(FlightTable::new(&[0.0], &a[..1], &a[..1]), Err(SinsError::TooFewSamples { count: 1 }));
        assert_eq!(
            FlightTable::new(&[0.0, 1.0, 1.0], &a, &a),
            Err(SinsError::TimeNotIncreasing { row: 2, t_s: 1.0, previous_s: 1.0 })
        );
        assert!(matches!(
            FlightTable::new(&[0.0, 1.0, 2.0], &a[..2], &a),
            Err(SinsError::LengthMismatch { expected: 3, found: 2, .. })
        ));
        assert!(matches!(
            FlightTable::new(&[0.0, 1e-320], &[[0.0; 3], [1.0, 0.0, 0.0]], &a[..2]),
            Err(SinsError::SamplesTooClose { index: 0, .. })
        ));
        let mut bad = a;
        bad[1][2] = f64::NAN;
        match FlightTable::new(&[0.0, 1.0, 2.0], &a, &bad) {
            Err(SinsError::NonFinite { field, .. }) => assert_eq!(field, "flight.rate_rad_s[1][2]"),
            other => panic!("{other:?}"),
        }
    }
}
