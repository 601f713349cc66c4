//! A block's sensor errors in lanes: each row's two triads as the model's affine maps
//! ([`SensorErrors`], two [`AffineError`]s: `d = b + M x`, docs/METHOD.md section 3), one row per
//! lane, and the errors and measured inputs they give, computed lane by lane with the operations
//! of the scalar model in its order.
use super::dispatch::LANE_GROUPS_PER_BLOCK;
use super::lanes::{array_in_place, Lanes};
use crate::model::{AffineError, BodyInputs, SensorErrors, TriadErrors};
use crate::run::SENSOR_PARAMETERS;
use nalgebra::Vector3;

/// One triad's `x -> b + M x` for `L` rows: [`AffineError`] lane by lane.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct AffineLanes<const L: usize> {
    /// `b`, in the sensor's SI unit.
    bias: [Lanes<L>; 3],
    /// `M`, row-major.
    matrix: [Lanes<L>; 9],
}

impl<const L: usize> AffineLanes<L> {
    /// Sets lane `l` to `e`.
    fn set_lane(&mut self, l: usize, e: &AffineError) {
        for i in 0..3 {
            self.bias[i].0[l] = e.bias[i];
            for j in 0..3 {
                self.matrix[3 * i + j].0[l] = e.matrix[(i, j)];
            }
        }
    }

    /// The error at the true value `x`, as [`AffineError::error`] computes it: `b + M x`, with
    /// nalgebra's `M x` summed over the columns, `(m_i0 x0 + m_i1 x1) + m_i2 x2`.
    #[inline(always)]
    fn error(&self, x: &Vector3<f64>) -> [Lanes<L>; 3] {
        let (b, m) = (&self.bias, &self.matrix);
        array_in_place!(3, |i| {
            b[i] + (m[3 * i] * Lanes::splat(x[0])
                + m[3 * i + 1] * Lanes::splat(x[1])
                + m[3 * i + 2] * Lanes::splat(x[2]))
        })
    }

    /// The measured `x + (b + M x)`: the true value plus [`Self::error`], as
    /// [`crate::run::Problem::run_nonlinear`] adds [`AffineError::error`] to it.
    #[inline(always)]
    fn measured(&self, x: &Vector3<f64>) -> [Lanes<L>; 3] {
        let e = self.error(x);
        array_in_place!(3, |i| Lanes::splat(x[i]) + e[i])
    }
}

/// Both triads' errors of `L` rows: [`SensorErrors`] lane by lane.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct SensorLanes<const L: usize> {
    accelerometer: AffineLanes<L>,
    gyro: AffineLanes<L>,
}

/// `W` and `omega` of `L` rows at one time, as lanes: the sensor errors `(dW, d omega)` (the
/// linear model) or the measured inputs (the exact error).
pub(super) type InputLanes<const L: usize> = ([Lanes<L>; 3], [Lanes<L>; 3]);

impl<const L: usize> SensorLanes<L> {
    /// The sensor errors `(dW, d omega)` at the true inputs, as [`SensorErrors::drive`] gives them.
    #[inline(always)]
    pub(super) fn errors(&self, truth: &BodyInputs) -> InputLanes<L> {
        (self.accelerometer.error(&truth.accel_m_s2), self.gyro.error(&truth.rate_rad_s))
    }

    /// The measured inputs `(W + dW, omega + d omega)` at the true inputs, as
    /// [`crate::run::Problem::run_nonlinear`] gives them to the SINS.
    #[inline(always)]
    pub(super) fn measured(&self, truth: &BodyInputs) -> InputLanes<L> {
        (self.accelerometer.measured(&truth.accel_m_s2), self.gyro.measured(&truth.rate_rad_s))
    }

    /// The 24 sensor parameters in [`crate::run::linear_index`] order (bias and `M` row-major,
    /// accelerometer then gyro): the columns of the sensitivities they multiply.
    #[inline(always)]
    pub(super) fn linear_parameters(&self) -> [Lanes<L>; 24] {
        let (a, g) = (&self.accelerometer, &self.gyro);
        array_in_place!(24, |j| match j {
            0..3 => a.bias[j],
            3..12 => a.matrix[j - 3],
            12..15 => g.bias[j - 12],
            _ => g.matrix[j - 15],
        })
    }

    /// The rows of `params` (at most `L`) as lanes; a row that cannot be run is left `false` in
    /// `usable` and its lane computes with zeros.
    #[inline(always)]
    fn from_rows(params: &[f64], usable: &mut [bool; L]) -> Self {
        let mut lanes = Self::default();
        for (l, row) in params.chunks_exact(SENSOR_PARAMETERS).enumerate().take(L) {
            if let Some(e) = row_sensor_errors(row) {
                usable[l] = true;
                lanes.accelerometer.set_lane(l, &e.accelerometer);
                lanes.gyro.set_lane(l, &e.gyro);
            }
        }
        lanes
    }
}

/// A row's sensor errors as the affine maps of both triads, or `None` for a row the scalar
/// reference must judge (it names what is wrong).
fn row_sensor_errors(row: &[f64]) -> Option<SensorErrors> {
    let triad = |field: &str, values: &[f64]| -> Option<AffineError> {
        let values: &[f64; 12] = values.try_into().ok()?;
        let t = TriadErrors::from_array(field, values).ok()?;
        t.validate(field).ok()?;
        Some(t.affine())
    };
    Some(SensorErrors {
        accelerometer: triad("accelerometer", &row[..12])?,
        gyro: triad("gyro", &row[12..SENSOR_PARAMETERS])?,
    })
}

/// The sensor errors of a block's lane groups ([`SensorLanes::from_rows`]) and how many groups
/// it has.
#[inline(always)]
pub(super) fn block_sensor_lanes<const L: usize>(
    params: &[f64],
    usable: &mut [[bool; L]; LANE_GROUPS_PER_BLOCK],
) -> ([SensorLanes<L>; LANE_GROUPS_PER_BLOCK], usize) {
    let mut lanes = [SensorLanes::<L>::default(); LANE_GROUPS_PER_BLOCK];
    let mut groups = 0;
    for (g, rows) in params.chunks(L * SENSOR_PARAMETERS).enumerate().take(LANE_GROUPS_PER_BLOCK) {
        lanes[g] = SensorLanes::from_rows(rows, &mut usable[g]);
        groups = g + 1;
    }
    (lanes, groups)
}
