//! The linear model's final errors superposed from its sensitivities: [`SuperposedBatch`].
use super::dispatch::{answer_blocks, mark_computed, BatchOut, BlockKernel, SimdPath, LANE_GROUPS_PER_BLOCK};
use super::lanes::Lanes;
use super::sensor_lanes::block_sensor_lanes;
use crate::error::Result;
use crate::model::{angle_errors_with, angles_from_dcm, small_rotation, AttitudeExtraction, TriadErrors};
use crate::run::{Sensitivity, STATE_ROWS};
use nalgebra::{Matrix3, Vector3};

/// What the superposition keeps of one output time.
#[derive(Debug, Clone)]
struct SuperposedTime {
    /// The nominal attitude and its angles (9).
    a: Matrix3<f64>,
    angles_rad: Vector3<f64>,
    /// `(dV, dR, dA)` of the scenario's initial errors alone.
    initial: [f64; STATE_ROWS],
    /// `S`'s columns of the 24 sensor parameters, by state row.
    sensor: [[f64; 24]; STATE_ROWS],
}

impl SuperposedTime {
    /// The error state `(dV, dR, dA)` of the rows with the 24 sensor parameters `p`: the initial
    /// errors' part plus `S p`, summed column by column in the order of `p`.
    #[inline(always)]
    fn state<const L: usize>(&self, p: &[Lanes<L>; 24]) -> [Lanes<L>; STATE_ROWS] {
        let mut x = [Lanes::<L>::splat(0.0); STATE_ROWS];
        // dV and dR (rows 0..6) depend on all 24; dA (rows 6..15) on the gyro's 12 alone (the
        // accelerometer's columns of S are exactly zero there).
        for (i, xi) in x.iter_mut().enumerate() {
            let first = if i < 6 { 0 } else { 12 };
            let mut acc = Lanes::splat(self.initial[i]);
            for (coefficient, pj) in self.sensor[i].iter().zip(p).skip(first) {
                acc = acc + *coefficient * *pj;
            }
            *xi = acc;
        }
        x
    }

    /// Lane `l`'s errors `(dR, dV, angle errors, phi)` of the error state `x` (scalar code).
    fn lane_errors<const L: usize>(
        &self,
        x: &[Lanes<L>; STATE_ROWS],
        l: usize,
        extraction: AttitudeExtraction,
    ) -> [Vector3<f64>; 4] {
        let e = |i: usize| x[i].0[l];
        let da = Matrix3::new(e(6), e(7), e(8), e(9), e(10), e(11), e(12), e(13), e(14));
        [
            Vector3::new(e(3), e(4), e(5)),
            Vector3::new(e(0), e(1), e(2)),
            angle_errors_with(&self.a, &self.angles_rad, &da, extraction),
            small_rotation(&self.a, &da),
        ]
    }
}

/// The final errors of the linear model (8) for many rows of sensor errors: `S p`, the
/// sensitivities of the scenario's nominal integrated once (module doc).
#[derive(Debug, Clone)]
pub struct SuperposedBatch {
    // (the superposition of the module doc)
    times: Vec<SuperposedTime>,
    extraction: AttitudeExtraction,
}

impl SuperposedBatch {
    /// The final errors of `base` (its own sensor errors play no part; its initial errors are every
    /// row's). The initial errors' part is the run of `base` without sensor errors itself, so a
    /// row without sensor errors is that run to the bit. Any gravity model: the sensitivities are
    /// integrated by the scalar code, and the rows only combine them.
    pub fn new(base: &crate::run::Problem) -> Result<Self> {
        let mut p = base.clone();
        p.accelerometer = TriadErrors::ZERO;
        p.gyro = TriadErrors::ZERO;
        p.output_every = usize::MAX;
        let s = Sensitivity::compute(&p)?;
        let (nominal, e) = p.final_linear_state()?;
        let m = &s.matrices[s.last()];
        let initial = [e.dv_m_s.x, e.dv_m_s.y, e.dv_m_s.z, e.dr_m.x, e.dr_m.y, e.dr_m.z];
        let times = vec![SuperposedTime {
            a: nominal.a,
            angles_rad: angles_from_dcm(&nominal.a),
            initial: std::array::from_fn(|i| if i < 6 { initial[i] } else { e.da[((i - 6) / 3, (i - 6) % 3)] }),
            sensor: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
        }];
        Ok(Self { times, extraction: p.attitude_extraction })
    }

    /// Output times per row.
    #[must_use]
    pub fn times(&self) -> usize {
        self.times.len()
    }

    /// The errors of every row of `params` (rows of [`crate::run::SENSOR_PARAMETERS`]) into `out`
    /// (rows of `3 times()`); `computed[i]` is set true for each row answered, false for a row
    /// left to [`crate::run::Problem::run_linear`] (which names what is wrong with it).
    pub fn run(&self, path: SimdPath, params: &[f64], out: BatchOut<'_>, computed: &mut [bool]) -> Result<()> {
        answer_blocks(path, self, 3 * self.times(), params, out, computed)
    }
}

impl BlockKernel for SuperposedBatch {
    #[inline(always)]
    fn answer_block<const L: usize>(
        &self,
        _first: usize,
        params: &[f64],
        out: &mut BatchOut<'_>,
        computed: &mut [bool],
    ) -> Result<()> {
        let mut usable = [[false; L]; LANE_GROUPS_PER_BLOCK];
        let (sensors, groups) = block_sensor_lanes::<L>(params, &mut usable);
        for g in 0..groups {
            let p = sensors[g].linear_parameters();
            let used = (computed.len() - g * L).min(L);
            for (slot, t) in self.times.iter().enumerate() {
                let x = t.state(&p);
                out.write_group(g, used, self.times(), slot, &mut usable[g], |l| t.lane_errors(&x, l, self.extraction));
            }
        }
        mark_computed(computed, &usable);
        Ok(())
    }
}
