//! The linear model (8) (docs/METHOD.md section 4) integrated in lanes along the shared nominal:
//! [`LinearBatch`].
use super::dispatch::{answer_blocks, BatchOut, SimdPath};
use super::lane_model::LaneModel;
use super::lanes::{array_in_place, Lanes};
use super::schedule::{StepTable, TableStep};
use super::sensor_lanes::{InputLanes, SensorLanes};
use crate::error::Result;
use crate::model::{angle_errors_with, angles_from_dcm, small_rotation, AttitudeExtraction};
use crate::model::{BodyInputs, ErrorState, J2ErrorTerms, NavState};
use crate::run::Problem;
use nalgebra::{Matrix3, Vector3};
use std::sync::atomic::AtomicBool;

/// The nominal at one RK4 stage, as the error model (8) uses it.
#[derive(Debug, Clone, Copy)]
struct NominalStage {
    a: Matrix3<f64>,
    /// `rho = R - c`, `|rho|^2` and `mu / |rho|^3` of [`crate::model::Gravity::acceleration_and_error`].
    rho: Vector3<f64>,
    r2: f64,
    mu_r3: f64,
    /// The J2 part of `G dR` there, when the field has it.
    j2: Option<J2ErrorTerms>,
}

/// The linear model (8) for many rows of sensor errors, integrated in lanes: the nominal's stages
/// of every step computed once, each row's error state advanced by the operations of
/// [`Problem::run_linear`] in its order, so that a row equals its single run bit for bit.
#[derive(Debug, Clone)]
pub struct LinearBatch {
    /// The nominal at the four stages of every step; the nominal attitude and its angles at each
    /// output slot.
    table: StepTable<[NominalStage; 4], (Matrix3<f64>, Vector3<f64>)>,
    /// The initial error state `(dV0, dR0, dA0)`, every row's.
    error0: ErrorState,
    gravity_on: bool,
    extraction: AttitudeExtraction,
}

impl LinearBatch {
    /// The batch of `base` (its sensor errors play no part; its initial errors are every row's):
    /// the nominal along the step schedule with the checks a run makes of it, every stage kept.
    pub fn new(base: &Problem, final_only: bool) -> Result<Self> {
        let gravity = base.gravity;
        let stage = |n: &NavState| {
            let rho = n.r_m - gravity.earth_center_m;
            let r2 = rho.norm_squared();
            let j2 = gravity.j2_error_terms(&n.r_m);
            NominalStage { a: n.a, rho, r2, mu_r3: gravity.mu_m3_s2 / (r2 * r2.sqrt()), j2 }
        };
        let mut table = StepTable::new(
            base,
            |stages| [stage(&stages[0]), stage(&stages[1]), stage(&stages[2]), stage(&stages[3])],
            |x| (x.a, angles_from_dcm(&x.a)),
        )?;
        if final_only {
            table.keep_final();
        }
        Ok(Self {
            table,
            error0: base.initial_error_state(),
            gravity_on: gravity.mu_m3_s2 != 0.0,
            extraction: base.attitude_extraction,
        })
    }

    /// Output times per row.
    #[must_use]
    pub fn times(&self) -> usize {
        self.table.slots_per_row()
    }

    /// The linear errors of every row of `params` into `out`, as [`SuperposedBatch::run`] does; a
    /// row left `false` in `computed` is for [`Problem::run_linear`]. `cancel` stops the batch
    /// within a window of steps ([`crate::error::SinsError::Cancelled`]).
    ///
    /// [`SuperposedBatch::run`]: super::superposed::SuperposedBatch::run
    pub fn run(
        &self,
        path: SimdPath,
        params: &[f64],
        out: BatchOut<'_>,
        computed: &mut [bool],
        cancel: Option<&AtomicBool>,
    ) -> Result<()> {
        answer_blocks(path, &LinearKernel { batch: self, cancel }, 3 * self.times(), params, out, computed)
    }
}

/// A [`LinearBatch`] run: the batch and what stops it.
struct LinearKernel<'a> {
    batch: &'a LinearBatch,
    cancel: Option<&'a AtomicBool>,
}

/// `L` runs' error states of (8): `dV`, `dR`, `dA` (row-major).
#[derive(Clone, Copy)]
struct ErrorLanes<const L: usize> {
    dv: [Lanes<L>; 3],
    dr: [Lanes<L>; 3],
    da: [Lanes<L>; 9],
}

impl<const L: usize> ErrorLanes<L> {
    /// `self + h k`, as [`crate::model::OdeState`] for [`ErrorState`].
    #[inline(always)]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        Self {
            dv: array_in_place!(3, |i| self.dv[i] + h * k.dv[i]),
            dr: array_in_place!(3, |i| self.dr[i] + h * k.dr[i]),
            da: array_in_place!(9, |i| self.da[i] + h * k.da[i]),
        }
    }

    /// The gravity error `G dR` at stage `s`, as [`crate::model::Gravity::acceleration_and_error`]
    /// computes it: the point mass' `(mu/|rho|^3) ((3 (rho . dR) / |rho|^2) rho - dR)`, plus J2's
    /// part when the field has it.
    #[inline(always)]
    fn gravity_error(&self, s: &NominalStage) -> [Lanes<L>; 3] {
        let dr = &self.dr;
        let dot = s.rho[0] * dr[0] + s.rho[1] * dr[1] + s.rho[2] * dr[2];
        let k = Lanes::splat(3.0) * dot;
        let k = k / Lanes::splat(s.r2);
        let point_mass = array_in_place!(3, |i| s.mu_r3 * (s.rho[i] * k - dr[i]));
        let Some(j) = &s.j2 else { return point_mass };
        // Eq. (9.2) applied to dR as `J2ErrorTerms::apply` does.
        let splat = Lanes::<L>::splat;
        let u_dr = splat(j.u[0]) * dr[0] + splat(j.u[1]) * dr[1] + splat(j.u[2]) * dr[2];
        let e_dr = splat(j.e[0]) * dr[0] + splat(j.e[1]) * dr[1] + splat(j.e[2]) * dr[2];
        let along_u = splat(j.u_factor) * u_dr - splat(j.ten_zeta) * e_dr;
        let along_e = splat(2.0) * e_dr - splat(j.ten_zeta) * u_dr;
        array_in_place!(3, |i| {
            let bracket = (splat(j.dr_factor) * dr[i] + along_u * splat(j.u[i])) + along_e * splat(j.e[i]);
            point_mass[i] + splat(j.minus_k_r5) * bracket
        })
    }

    /// The right-hand side of (8) at one stage, as [`crate::model::error_derivative`] computes it:
    /// `A dW + dA W + G dR`, `dV`, `A skew(d omega) + dA skew(omega)`.
    #[inline(always)]
    fn derivative(&self, s: &NominalStage, truth: &BodyInputs, de: &InputLanes<L>, gravity_on: bool) -> Self {
        let (a, da, (accel_error, rate_error)) = (&s.a, &self.da, de);
        let (w, omega) = (&truth.accel_m_s2, &truth.rate_rad_s);
        let dg = if gravity_on { self.gravity_error(s) } else { [Lanes::splat(0.0); 3] };
        let splat = Lanes::<L>::splat;
        Self {
            dv: array_in_place!(3, |i| {
                let a_de = a[(i, 0)] * accel_error[0] + a[(i, 1)] * accel_error[1] + a[(i, 2)] * accel_error[2];
                let da_w = da[3 * i] * splat(w[0]) + da[3 * i + 1] * splat(w[1]) + da[3 * i + 2] * splat(w[2]);
                a_de + da_w + dg[i]
            }),
            dr: self.dv,
            da: array_in_place!(9, |k| {
                let (i, j) = (k / 3, k % 3);
                let (d0, d1, d2) = (da[3 * i], da[3 * i + 1], da[3 * i + 2]);
                let (a0, a1, a2) = (a[(i, 0)], a[(i, 1)], a[(i, 2)]);
                let (ex, ey, ez) = (rate_error[0], rate_error[1], rate_error[2]);
                // mul_skew(A, d omega) + mul_skew(dA, omega), column j.
                match j {
                    0 => (a1 * ez - a2 * ey) + (d1 * splat(omega[2]) - d2 * splat(omega[1])),
                    1 => (a2 * ex - a0 * ez) + (d2 * splat(omega[0]) - d0 * splat(omega[2])),
                    _ => (a0 * ey - a1 * ex) + (d0 * splat(omega[1]) - d1 * splat(omega[0])),
                }
            }),
        }
    }
}

impl LaneModel for LinearKernel<'_> {
    type Nominal = [NominalStage; 4];
    type State<const L: usize> = ErrorLanes<L>;

    fn steps(&self) -> &[TableStep<[NominalStage; 4]>] {
        &self.batch.table.steps
    }
    fn start_kept(&self) -> bool {
        self.batch.table.start_kept
    }
    fn slots_per_row(&self) -> usize {
        self.batch.times()
    }
    fn cancel(&self) -> Option<&AtomicBool> {
        self.cancel
    }

    #[inline(always)]
    fn initial_state<const L: usize>(&self, _first: usize, _used: usize) -> ErrorLanes<L> {
        let e0 = &self.batch.error0;
        ErrorLanes {
            dv: array_in_place!(3, |i| Lanes::splat(e0.dv_m_s[i])),
            dr: array_in_place!(3, |i| Lanes::splat(e0.dr_m[i])),
            da: array_in_place!(9, |k| Lanes::splat(e0.da[(k / 3, k % 3)])),
        }
    }

    /// The sensor errors `(dW, d omega)`.
    #[inline(always)]
    fn drive<const L: usize>(sensors: &SensorLanes<L>, truth: &BodyInputs) -> InputLanes<L> {
        sensors.errors(truth)
    }

    #[inline(always)]
    fn add_scaled<const L: usize>(x: &ErrorLanes<L>, k: &ErrorLanes<L>, h: f64) -> ErrorLanes<L> {
        x.add_scaled(k, h)
    }

    #[inline(always)]
    fn derivative<const L: usize>(
        &self,
        x: &ErrorLanes<L>,
        step: &TableStep<[NominalStage; 4]>,
        stage: usize,
        driven: &InputLanes<L>,
    ) -> ErrorLanes<L> {
        x.derivative(&step.nominal[stage], step.stage_inputs(stage), driven, self.batch.gravity_on)
    }

    #[inline(always)]
    fn largest<const L: usize>(x: &ErrorLanes<L>, big: Lanes<L>) -> Lanes<L> {
        big.max_abs(&x.dv).max_abs(&x.dr).max_abs(&x.da)
    }

    /// The linear model has no state a run refuses on the way: a row that diverged is not finite
    /// at the end (inf and NaN persist through (8)).
    #[inline(always)]
    fn clear_refused<const L: usize>(&self, _x: &ErrorLanes<L>, _usable: &mut [bool; L]) {}

    #[inline(always)]
    fn lane_is_finite<const L: usize>(x: &ErrorLanes<L>, l: usize) -> bool {
        [&x.dv[..], &x.dr[..], &x.da[..]].iter().all(|v| v.iter().all(|c| c.0[l].is_finite()))
    }

    /// Scalar: the angles (9) per lane.
    fn lane_errors<const L: usize>(&self, x: &ErrorLanes<L>, l: usize, slot: usize) -> [Vector3<f64>; 4] {
        let (a, angles) = &self.batch.table.slots[slot];
        let d = |k: usize| x.da[k].0[l];
        let da = Matrix3::new(d(0), d(1), d(2), d(3), d(4), d(5), d(6), d(7), d(8));
        [
            Vector3::new(x.dr[0].0[l], x.dr[1].0[l], x.dr[2].0[l]),
            Vector3::new(x.dv[0].0[l], x.dv[1].0[l], x.dv[2].0[l]),
            angle_errors_with(a, angles, &da, self.batch.extraction),
            small_rotation(a, &da),
        ]
    }
}
