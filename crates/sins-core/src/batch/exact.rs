//! The exact error (docs/METHOD.md section 6) in lanes: the SINS's navigation equations (7) of
//! every row along one true solution integrated once, [`ExactBatch`].
use super::dispatch::{answer_blocks, BatchOut, SimdPath};
use super::lane_model::LaneModel;
use super::lanes::{array_in_place, Lanes};
use super::schedule::{StepTable, TableStep};
use super::sensor_lanes::{InputLanes, SensorLanes};
use crate::error::{Result, SinsError};
use crate::model::{angle_differences, angles_from_dcm, rotation_log, BodyInputs, Gravity, NavState};
use crate::run::{Problem, ATTITUDE_DRIFT_LIMIT};
use nalgebra::{Matrix3, Vector3};
use std::sync::atomic::AtomicBool;

/// The exact error (docs/METHOD.md section 6) for many rows of sensor errors, along one true
/// solution integrated once.
#[derive(Debug, Clone)]
pub struct ExactBatch {
    /// The step schedule; the true state and its angles at each output slot.
    table: StepTable<(), (NavState, Vector3<f64>)>,
    /// The SINS's initial state, every row's.
    sins0: NavState,
    gravity: Gravity,
}

impl ExactBatch {
    /// The batch of `base` (its sensor errors play no part; its initial errors are every row's):
    /// the step schedule and the true solution, with the checks a run makes of it.
    pub fn new(base: &Problem, final_only: bool) -> Result<Self> {
        let mut table = StepTable::new(base, |_| (), |x| (*x, angles_from_dcm(&x.a)))?;
        if final_only {
            table.keep_final();
        }
        Ok(Self { table, sins0: base.erroneous_initial_state(), gravity: base.gravity })
    }

    /// Keeps only the output rows `rows` (indices of the run's output times, increasing): they
    /// become the slots `0 .. rows.len()` of every row's output.
    pub fn keep_outputs(&mut self, rows: &[usize]) {
        self.table.keep_outputs(rows);
    }

    /// Output times per row.
    #[must_use]
    pub fn times(&self) -> usize {
        self.table.slots_per_row()
    }

    /// The exact errors of every row of `params` into `out`, as [`SuperposedBatch::run`] does; a
    /// row left `false` in `computed` is for [`Problem::run_nonlinear`]. `cancel` stops the batch
    /// within a window of steps ([`SinsError::Cancelled`]).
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
        let kernel = ExactKernel { batch: self, j2: self.gravity.j2_constant(), initial: None, cancel };
        answer_blocks(path, &kernel, 3 * self.times(), params, out, computed)
    }

    /// [`Self::run`] with each row's own initial SINS state `(R0 + dR0, V0 + dV0, A0')`
    /// ([`Problem::erroneous_initial_state`]) instead of the base's: the exact-error Monte Carlo,
    /// whose samples differ in their initial errors too.
    pub fn run_from(
        &self,
        path: SimdPath,
        params: &[f64],
        initial: &[NavState],
        out: BatchOut<'_>,
        computed: &mut [bool],
        cancel: Option<&AtomicBool>,
    ) -> Result<()> {
        if initial.len() != computed.len() {
            return Err(SinsError::Invalid {
                field: "batch".into(),
                reason: format!("{} initial states for {} rows", initial.len(), computed.len()),
            });
        }
        let kernel = ExactKernel { batch: self, j2: self.gravity.j2_constant(), initial: Some(initial), cancel };
        answer_blocks(path, &kernel, 3 * self.times(), params, out, computed)
    }
}

/// An [`ExactBatch`] run: the batch, its rows' initial states and what stops it.
struct ExactKernel<'a> {
    batch: &'a ExactBatch,
    /// J2's `k` and axis ([`Gravity::j2_constant`]), when the field has it.
    j2: Option<(f64, Vector3<f64>)>,
    /// Every row's initial SINS state, if not the base's.
    initial: Option<&'a [NavState]>,
    cancel: Option<&'a AtomicBool>,
}

/// `L` runs' navigation states (7): position, velocity, DCM (row-major).
#[derive(Clone, Copy)]
struct NavLanes<const L: usize> {
    r: [Lanes<L>; 3],
    v: [Lanes<L>; 3],
    a: [Lanes<L>; 9],
}

impl<const L: usize> NavLanes<L> {
    #[inline(always)]
    fn splat(n: &NavState) -> Self {
        Self {
            r: array_in_place!(3, |i| Lanes::splat(n.r_m[i])),
            v: array_in_place!(3, |i| Lanes::splat(n.v_m_s[i])),
            a: array_in_place!(9, |k| Lanes::splat(n.a[(k / 3, k % 3)])),
        }
    }

    /// Sets lane `l` to `n`.
    fn set_lane(&mut self, l: usize, n: &NavState) {
        for i in 0..3 {
            self.r[i].0[l] = n.r_m[i];
            self.v[i].0[l] = n.v_m_s[i];
        }
        for (k, a) in self.a.iter_mut().enumerate() {
            a.0[l] = n.a[(k / 3, k % 3)];
        }
    }

    /// Lane `l` as a state.
    #[inline(always)]
    fn lane(&self, l: usize) -> NavState {
        let a = |k: usize| self.a[k].0[l];
        NavState {
            r_m: Vector3::new(self.r[0].0[l], self.r[1].0[l], self.r[2].0[l]),
            v_m_s: Vector3::new(self.v[0].0[l], self.v[1].0[l], self.v[2].0[l]),
            a: Matrix3::new(a(0), a(1), a(2), a(3), a(4), a(5), a(6), a(7), a(8)),
        }
    }

    /// `self + h k`, as [`crate::model::OdeState`] for [`NavState`].
    #[inline(always)]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        Self {
            r: array_in_place!(3, |i| self.r[i] + h * k.r[i]),
            v: array_in_place!(3, |i| self.v[i] + h * k.v[i]),
            a: array_in_place!(9, |i| self.a[i] + h * k.a[i]),
        }
    }

    /// `rho = R - c` and `|rho|^2`.
    #[inline(always)]
    fn centre_offset(&self, gravity: &Gravity) -> ([Lanes<L>; 3], Lanes<L>) {
        let c = &gravity.earth_center_m;
        let rho: [Lanes<L>; 3] = array_in_place!(3, |i| self.r[i] - Lanes::splat(c[i]));
        let r2 = rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2];
        (rho, r2)
    }

    /// `g(R)` as [`Gravity::acceleration`] computes it: the point mass' `(-mu / |rho|^3) rho`,
    /// plus J2's (9.1) when the field has it.
    #[inline(always)]
    fn gravity(&self, gravity: &Gravity, j2: Option<(f64, Vector3<f64>)>) -> [Lanes<L>; 3] {
        if gravity.mu_m3_s2 == 0.0 {
            return [Lanes::splat(0.0); 3];
        }
        let (rho, r2) = self.centre_offset(gravity);
        let k = Lanes::splat(-gravity.mu_m3_s2) / (r2 * r2.sqrt());
        let point_mass = array_in_place!(3, |i| k * rho[i]);
        let Some((k_j2, e)) = j2 else { return point_mass };
        // Eq. (9.1) as `J2Local` evaluates it: u = rho / |rho|, zeta = u . e,
        // -(k/|rho|^4) ((1 - 5 zeta^2) u + 2 zeta e).
        let splat = Lanes::<L>::splat;
        let r = r2.sqrt();
        let u: [Lanes<L>; 3] = array_in_place!(3, |i| rho[i] / r);
        let minus_k_r4 = splat(-k_j2) / (r2 * r2);
        let zeta = u[0] * splat(e[0]) + u[1] * splat(e[1]) + u[2] * splat(e[2]);
        let (along_u, along_e) = (splat(1.0) - splat(5.0) * zeta * zeta, splat(2.0) * zeta);
        array_in_place!(3, |i| point_mass[i] + minus_k_r4 * (along_u * u[i] + along_e * splat(e[i])))
    }

    /// The right-hand side of (7) with measured `W`, `omega`, as [`crate::model::derivative`]
    /// computes it.
    #[inline(always)]
    fn derivative(&self, (accel, rate): &InputLanes<L>, gravity: &Gravity, j2: Option<(f64, Vector3<f64>)>) -> Self {
        let a = &self.a;
        let g = self.gravity(gravity, j2);
        let (wx, wy, wz) = (rate[0], rate[1], rate[2]);
        Self {
            r: self.v,
            v: array_in_place!(3, |i| a[3 * i] * accel[0] + a[3 * i + 1] * accel[1] + a[3 * i + 2] * accel[2] + g[i]),
            // mul_skew: column j of A skew(w) is A (w x e_j).
            a: array_in_place!(9, |k| {
                let (i, j) = (k / 3, k % 3);
                let (c0, c1, c2) = (a[3 * i], a[3 * i + 1], a[3 * i + 2]);
                match j {
                    0 => c1 * wz - c2 * wy,
                    1 => c2 * wx - c0 * wz,
                    _ => c0 * wy - c1 * wx,
                }
            }),
        }
    }

    /// Lanes whose DCM has drifted towards [`ATTITUDE_DRIFT_LIMIT`] (half of it, so that every
    /// lane the scalar check would refuse is caught) or whose position is near the Earth's centre
    /// ([`Gravity::min_distance_m`]); NaN is flagged too.
    #[inline(always)]
    fn suspect(&self, gravity: &Gravity) -> [bool; L] {
        let a = &self.a;
        let mut drift2 = Lanes::splat(0.0);
        for j in 0..3 {
            for k in 0..3 {
                let ata = a[j] * a[k] + a[3 + j] * a[3 + k] + a[6 + j] * a[6 + k];
                let d = if j == k { ata - Lanes::splat(1.0) } else { ata };
                drift2 = drift2 + d * d;
            }
        }
        let limit2 = 0.25 * ATTITUDE_DRIFT_LIMIT * ATTITUDE_DRIFT_LIMIT;
        let mut out: [bool; L] = array_in_place!(L, |l| drift2.0[l].is_nan() || drift2.0[l] > limit2);
        if gravity.mu_m3_s2 > 0.0 {
            let (_, r2) = self.centre_offset(gravity);
            let min2 = gravity.min_distance_m().powi(2) * (1.0 + 1e-9);
            for (o, r2) in out.iter_mut().zip(r2.0) {
                *o |= r2.is_nan() || r2 <= min2;
            }
        }
        out
    }
}

impl LaneModel for ExactKernel<'_> {
    type Nominal = ();
    type State<const L: usize> = NavLanes<L>;

    fn steps(&self) -> &[TableStep<()>] {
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
    fn initial_state<const L: usize>(&self, first: usize, used: usize) -> NavLanes<L> {
        let mut x = NavLanes::<L>::splat(&self.batch.sins0);
        if let Some(initial) = self.initial {
            for l in 0..used {
                x.set_lane(l, &initial[first + l]);
            }
        }
        x
    }

    /// The measured inputs `(W + dW, omega + d omega)`.
    #[inline(always)]
    fn drive<const L: usize>(sensors: &SensorLanes<L>, truth: &BodyInputs) -> InputLanes<L> {
        sensors.measured(truth)
    }

    #[inline(always)]
    fn add_scaled<const L: usize>(x: &NavLanes<L>, k: &NavLanes<L>, h: f64) -> NavLanes<L> {
        x.add_scaled(k, h)
    }

    #[inline(always)]
    fn derivative<const L: usize>(
        &self,
        x: &NavLanes<L>,
        _step: &TableStep<()>,
        _stage: usize,
        driven: &InputLanes<L>,
    ) -> NavLanes<L> {
        x.derivative(driven, &self.batch.gravity, self.j2)
    }

    #[inline(always)]
    fn largest<const L: usize>(x: &NavLanes<L>, big: Lanes<L>) -> Lanes<L> {
        big.max_abs(&x.r).max_abs(&x.v).max_abs(&x.a)
    }

    #[inline(always)]
    fn clear_refused<const L: usize>(&self, x: &NavLanes<L>, usable: &mut [bool; L]) {
        for (ok, suspect) in usable.iter_mut().zip(x.suspect(&self.batch.gravity)) {
            *ok &= !suspect;
        }
    }

    #[inline(always)]
    fn lane_is_finite<const L: usize>(x: &NavLanes<L>, l: usize) -> bool {
        x.lane(l).is_finite()
    }

    /// Scalar: angles and `log` per lane.
    fn lane_errors<const L: usize>(&self, x: &NavLanes<L>, l: usize, slot: usize) -> [Vector3<f64>; 4] {
        let (truth, truth_angles) = &self.batch.table.slots[slot];
        let sins = x.lane(l);
        [
            sins.r_m - truth.r_m,
            sins.v_m_s - truth.v_m_s,
            angle_differences(&angles_from_dcm(&sins.a), truth_angles),
            rotation_log(&(sins.a * truth.a.transpose())),
        ]
    }
}
