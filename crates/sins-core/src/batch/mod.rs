//! The batch engine: many runs of one scenario that differ only in their sensor errors (one row of
//! [`SENSOR_PARAMETERS`] SI numbers each), computed together (docs/METHOD.md section 7).
//!
//! What every row shares is computed once: the flight's inputs on the step schedule, the nominal
//! (true) solution and its checks. What differs is laid out structure-of-arrays, one run per SIMD
//! lane, so that one instruction advances `L` runs: [`SimdPath`] picks `L` and the instruction set
//! at run time (8 lanes with AVX-512, 4 with AVX2, 2 with the SSE2 every x86-64 has), from one
//! portable build. The kernels are written once, generic over `L`, and compiled once per path
//! inside a `#[target_feature]` function; each lane does the very operations of the scalar
//! reference in the same order and without fused multiply-adds, so every path gives the same bits.
//!
//! - [`LinearBatch`], the linear model (8): the nominal's four stages of every step computed once,
//!   the error state of each row in the lanes, the same operations as [`Problem::run_linear`].
//! - [`SuperposedBatch`], the linear model's final errors: (8) is exactly linear in the sensor
//!   errors, so a row's error is `S(t) p` ([`crate::run`]), the sensitivities integrated
//!   once and superposed with the row's 24 linear parameters `p` (the bias and `M` entries of both
//!   triads): 252 products per row instead of an integration. Its rounding differs from a run's
//!   (the columns are integrated apart): it agrees with [`Problem::run_linear`] to about 4e-13 of
//!   the row's largest value, not to the bit (a row without sensor errors: to the bit).
//! - [`ExactBatch`], the exact error (docs/METHOD.md section 6): the true solution integrated once,
//!   the SINS's navigation equations (7) with each row's measured inputs in the lanes, with the
//!   checks of [`Problem::run_nonlinear`] at every step.
//!
//! A lane that fails a check, or whose result is not finite, is not an answer: the row is left
//! to the scalar reference ([`Problem::run_linear`], [`Problem::run_nonlinear`]), which gives
//! the result or the error naming the time, exactly as a single run does.
// The lane operations must be inlined into the `#[target_feature]` functions to be compiled with
// those features; `inline` is only a hint.
#![allow(clippy::inline_always)]

use crate::error::{Result, SinsError};
use crate::model::BodyInputs;
use crate::model::OdeState;
use crate::model::{angle_differences, angle_errors_with, small_rotation, AttitudeExtraction};
use crate::model::{angles_from_dcm, rotation_log};
use crate::model::{derivative, NavState};
use crate::model::{AffineError, TriadErrors};
use crate::model::{Gravity, J2ErrorTerms};
use crate::run::{check_attitude, for_each_step, Problem, Step, ATTITUDE_DRIFT_LIMIT, SENSOR_PARAMETERS};
use crate::run::{Sensitivity, STATE_ROWS};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use std::ops::{Add, Div, Mul, Sub};
use std::sync::atomic::{AtomicBool, Ordering};

/// The instruction set a batch kernel runs with, chosen at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdPath {
    /// AVX-512F: 8 runs per instruction.
    Avx512,
    /// AVX2 (with FMA, unused: fusing would change the rounding): 4 runs per instruction.
    Avx2,
    /// What the build target guarantees (SSE2 on x86-64): 2 runs per instruction.
    Baseline,
}

impl SimdPath {
    /// The widest path this processor supports.
    #[must_use]
    pub fn detected() -> Self {
        Self::supported()[0]
    }

    /// Every path this processor supports, widest first.
    #[must_use]
    pub fn supported() -> Vec<Self> {
        [Self::Avx512, Self::Avx2, Self::Baseline].into_iter().filter(|p| p.is_supported()).collect()
    }

    /// True when this processor can run the path.
    #[must_use]
    pub fn is_supported(self) -> bool {
        match self {
            Self::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"),
            #[cfg(not(target_arch = "x86_64"))]
            Self::Avx512 | Self::Avx2 => false,
        }
    }

    /// Runs per block: the lanes of one register.
    #[must_use]
    pub fn lanes(self) -> usize {
        match self {
            Self::Avx512 => 8,
            Self::Avx2 => 4,
            Self::Baseline => 2,
        }
    }

    /// Its name, as the benchmarks and `sins.simd_path()` print it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Avx512 => "avx512",
            Self::Avx2 => "avx2",
            Self::Baseline => "baseline",
        }
    }

    fn check(self) -> Result<()> {
        if self.is_supported() {
            Ok(())
        } else {
            Err(SinsError::Invalid {
                field: "simd path".into(),
                reason: format!("{} is not supported by this processor", self.name()),
            })
        }
    }
}

/// `[body(0), .., body(n - 1)]` built by a loop in place, not by a closure: the kernels' arrays
/// must be computed inside the `#[target_feature]` function, and closures handed to
/// `std::array::from_fn` are not reliably inlined into it (measured: they ran as separate
/// baseline functions, most of the time of a block).
macro_rules! array {
    ($n:expr, |$i:ident| $body:expr) => {{
        let mut out = [Default::default(); $n];
        for $i in 0..$n {
            out[$i] = $body;
        }
        out
    }};
}

/// `L` runs' values of one quantity, one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
struct V<const L: usize>([f64; L]);

impl<const L: usize> Default for V<L> {
    #[inline(always)]
    fn default() -> Self {
        Self([0.0; L])
    }
}

impl<const L: usize> V<L> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Self([x; L])
    }

    #[inline(always)]
    fn sqrt(self) -> Self {
        let mut out = self.0;
        for x in &mut out {
            *x = x.sqrt();
        }
        Self(out)
    }
}

/// `a op b` lane by lane, for the four arithmetic operators.
macro_rules! lane_operator {
    ($($trait:ident $method:ident $assign:tt),*) => {$(
        impl<const L: usize> $trait for V<L> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                let mut out = self.0;
                for (x, y) in out.iter_mut().zip(rhs.0) {
                    *x $assign y;
                }
                Self(out)
            }
        }
    )*};
}

lane_operator!(Add add +=, Sub sub -=, Mul mul *=, Div div /=);

impl<const L: usize> V<L> {
    /// The larger of `self` and `|x|` for each `x` of `values`, lane by lane (NaN is ignored: it
    /// persists to the end, where the lanes are checked finite).
    #[inline(always)]
    fn max_abs(self, values: &[Self]) -> Self {
        let mut out = self.0;
        for v in values {
            for (m, x) in out.iter_mut().zip(v.0) {
                *m = m.max(x.abs());
            }
        }
        Self(out)
    }
}

/// `h * k` lane by lane, `h` shared.
impl<const L: usize> Mul<V<L>> for f64 {
    type Output = V<L>;
    #[inline(always)]
    fn mul(self, rhs: V<L>) -> V<L> {
        let mut out = rhs.0;
        for x in &mut out {
            *x *= self;
        }
        V(out)
    }
}

/// One block's rows of the four outputs (row-major, `3 T` numbers per row).
pub struct BatchOut<'a> {
    /// `dR`, m.
    pub dr: &'a mut [f64],
    /// `dV`, m/s.
    pub dv: &'a mut [f64],
    /// Angle errors (9), rad.
    pub dangles: &'a mut [f64],
    /// `phi`, rad.
    pub phi: &'a mut [f64],
}

impl BatchOut<'_> {
    /// Writes the four vectors of row `row` at output slot `slot` (of `slots` per row); false when
    /// one of them is not finite.
    #[inline]
    fn put(&mut self, row: usize, slots: usize, slot: usize, values: [Vector3<f64>; 4]) -> bool {
        let at = 3 * (row * slots + slot);
        for (out, v) in [&mut *self.dr, &mut *self.dv, &mut *self.dangles, &mut *self.phi].into_iter().zip(values) {
            out[at..at + 3].copy_from_slice(v.as_slice());
        }
        values.iter().all(|v| v.iter().all(|x| x.is_finite()))
    }
}

/// A row's sensor errors as the affine maps of both triads, or `None` for a row the scalar
/// reference must judge (it names what is wrong).
fn row_errors(row: &[f64]) -> Option<(AffineError, AffineError)> {
    let triad = |field: &str, values: &[f64]| -> Option<AffineError> {
        let values: &[f64; 12] = values.try_into().ok()?;
        let t = TriadErrors::from_array(field, values).ok()?;
        t.validate(field).ok()?;
        Some(t.affine())
    };
    Some((triad("accelerometer", &row[..12])?, triad("gyro", &row[12..SENSOR_PARAMETERS])?))
}

/// Lane groups per block: a block of `GROUPS L` rows steps through the shared table a window of
/// [`WINDOW`] steps at a time, each group in turn, so that the window is read from cache by every
/// group (a table of thousands of steps, read once per group of `L` rows from memory, cost more
/// than the arithmetic).
const GROUPS: usize = 8;
/// Steps per window (a few tens of KB of table).
const WINDOW: usize = 64;

/// A kernel that answers one block of at most `GROUPS L` rows.
trait BlockKernel: Sync {
    /// Rows `first ..` of the batch: their parameters, outputs and `computed` flags.
    fn block<const L: usize>(
        &self,
        first: usize,
        params: &[f64],
        out: &mut BatchOut<'_>,
        computed: &mut [bool],
    ) -> Result<()>;
}

/// `kernel.block::<L>` compiled once per [`SimdPath`], with `L` its lanes; the path asked for.
fn run_block<K: BlockKernel>(
    path: SimdPath,
    kernel: &K,
    first: usize,
    params: &[f64],
    out: &mut BatchOut<'_>,
    computed: &mut [bool],
) -> Result<()> {
    match path {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => {
            #[target_feature(enable = "avx512f")]
            fn avx512<K: BlockKernel>(k: &K, f: usize, p: &[f64], o: &mut BatchOut<'_>, c: &mut [bool]) -> Result<()> {
                k.block::<8>(f, p, o, c)
            }
            // SAFETY: `run` checked `SimdPath::is_supported`: this processor has AVX-512F.
            unsafe { avx512(kernel, first, params, out, computed) }
        }
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 => {
            #[target_feature(enable = "avx2,fma")]
            fn avx2<K: BlockKernel>(k: &K, f: usize, p: &[f64], o: &mut BatchOut<'_>, c: &mut [bool]) -> Result<()> {
                k.block::<4>(f, p, o, c)
            }
            // SAFETY: `run` checked `SimdPath::is_supported`: this processor has AVX2 and FMA.
            unsafe { avx2(kernel, first, params, out, computed) }
        }
        _ => kernel.block::<2>(first, params, out, computed),
    }
}

/// Runs `kernel` over blocks of `path.lanes()` rows in parallel; each block gets its rows'
/// parameters, outputs (rows of `width` numbers) and `computed` flags.
fn run_blocks<K: BlockKernel>(
    path: SimdPath,
    kernel: &K,
    width: usize,
    params: &[f64],
    out: BatchOut<'_>,
    computed: &mut [bool],
) -> Result<()> {
    path.check()?;
    let rows = computed.len();
    if params.len() != rows * SENSOR_PARAMETERS
        || [&out.dr, &out.dv, &out.dangles, &out.phi].iter().any(|o| o.len() != rows * width)
    {
        return Err(SinsError::Invalid {
            field: "batch".into(),
            reason: format!("{rows} rows need {rows} x {SENSOR_PARAMETERS} parameters and {rows} x {width} outputs"),
        });
    }
    let (rows_per_block, BatchOut { dr, dv, dangles, phi }) = (GROUPS * path.lanes(), out);
    let w = rows_per_block * width;
    (dr.par_chunks_mut(w), dv.par_chunks_mut(w), dangles.par_chunks_mut(w), phi.par_chunks_mut(w))
        .into_par_iter()
        .zip(params.par_chunks(rows_per_block * SENSOR_PARAMETERS).zip(computed.par_chunks_mut(rows_per_block)))
        .enumerate()
        .try_for_each(|(b, ((dr, dv, dangles, phi), (p, c)))| {
            run_block(path, kernel, b * rows_per_block, p, &mut BatchOut { dr, dv, dangles, phi }, c)
        })
}

/// The parameters of a block's groups ([`lane_parameters`]) and how many groups it has.
#[inline(always)]
fn group_parameters<const L: usize>(params: &[f64], usable: &mut [[bool; L]; GROUPS]) -> ([[V<L>; 24]; GROUPS], usize) {
    let mut p = [[V::<L>::default(); 24]; GROUPS];
    let mut groups = 0;
    for (g, rows) in params.chunks(L * SENSOR_PARAMETERS).enumerate().take(GROUPS) {
        p[g] = lane_parameters::<L>(rows, &mut usable[g]);
        groups = g + 1;
    }
    (p, groups)
}

/// Rows `g L ..` of a block's `computed` from their groups' flags.
fn set_computed<const L: usize>(computed: &mut [bool], usable: &[[bool; L]; GROUPS]) {
    for (c, u) in computed.chunks_mut(L).zip(usable) {
        c.copy_from_slice(&u[..c.len()]);
    }
}

/// [`SinsError::Cancelled`] at the start of `window` if `cancel` is set.
#[inline(always)]
fn check_cancel(cancel: Option<&AtomicBool>, start_s: f64) -> Result<()> {
    if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
        Err(SinsError::Cancelled { t_s: start_s })
    } else {
        Ok(())
    }
}

/// One step of a schedule shared by every row: its start and the output slot it ends on.
trait SharedStep {
    fn start_s(&self) -> f64;
    fn slot(&self) -> Option<usize>;
}

/// A model integrated per row in lanes along a shared schedule ([`drive_lanes`]): the linear
/// model's error state, or the SINS's navigation state of the exact error.
trait LaneModel {
    /// One step of the schedule.
    type Step: SharedStep;
    /// The state of `L` rows.
    type State<const L: usize>: Copy;
    fn steps(&self) -> &[Self::Step];
    /// Whether output slot 0 is the start.
    fn start_kept(&self) -> bool;
    fn cancel(&self) -> Option<&AtomicBool>;
    /// The initial state of the `used` rows `first ..` of a group.
    fn initial<const L: usize>(&self, first: usize, used: usize) -> Self::State<L>;
    /// `x` advanced over `step` with the group's sensor parameters `p` (one RK4 step).
    fn advance<const L: usize>(&self, x: &Self::State<L>, step: &Self::Step, p: &[V<L>; 24]) -> Self::State<L>;
    /// `big` and the largest `|component|` of `x`, per lane.
    fn largest<const L: usize>(x: &Self::State<L>, big: V<L>) -> V<L>;
    /// Clears the lanes of `usable` whose state a single run would refuse at this step.
    fn check<const L: usize>(&self, x: &Self::State<L>, usable: &mut [bool; L]);
    /// Whether lane `l` of the final state is finite as a single run checks it.
    fn finite<const L: usize>(x: &Self::State<L>, l: usize) -> bool;
    /// The errors of group `g`'s `used` lanes at output `slot`; a lane whose output fails is
    /// cleared in `usable`.
    #[allow(clippy::too_many_arguments)]
    fn output<const L: usize>(
        &self,
        out: &mut BatchOut<'_>,
        g: usize,
        used: usize,
        x: &Self::State<L>,
        slot: usize,
        usable: &mut [bool; L],
    );
}

/// A block of rows `first ..` of a [`LaneModel`]: groups of `L` lanes walk the schedule a window
/// of [`WINDOW`] steps at a time (the window's part of the shared table stays in cache), each lane
/// checked and output as its single run would be; at the end a lane that is not finite, or that
/// passed [`LARGEST_ANSWERED`], is left to the scalar path.
#[inline(always)]
fn drive_lanes<M: LaneModel, const L: usize>(
    model: &M,
    first: usize,
    params: &[f64],
    out: &mut BatchOut<'_>,
    computed: &mut [bool],
) -> Result<()> {
    let mut usable = [[false; L]; GROUPS];
    let (p, groups) = group_parameters::<L>(params, &mut usable);
    let used = |g: usize| (computed.len() - g * L).min(L);
    // No closures here (`std::array::from_fn`): they are not inlined into the target-feature
    // functions, whose code would then be the baseline's.
    let mut x = [model.initial::<L>(first, used(0)); GROUPS];
    let mut largest = [V::<L>::splat(0.0); GROUPS];
    for g in 0..groups {
        x[g] = model.initial(first + g * L, used(g));
        largest[g] = M::largest(&x[g], largest[g]);
        model.check(&x[g], &mut usable[g]);
        if model.start_kept() {
            model.output(out, g, used(g), &x[g], 0, &mut usable[g]);
        }
    }
    for window in model.steps().chunks(WINDOW) {
        check_cancel(model.cancel(), window[0].start_s())?;
        for g in 0..groups {
            let (p, mut xg, mut big) = (&p[g], x[g], largest[g]);
            for step in window {
                xg = model.advance(&xg, step, p);
                big = M::largest(&xg, big);
                model.check(&xg, &mut usable[g]);
                if let Some(slot) = step.slot() {
                    model.output(out, g, used(g), &xg, slot, &mut usable[g]);
                }
            }
            (x[g], largest[g]) = (xg, big);
        }
    }
    for g in 0..groups {
        for (l, ok) in usable[g].iter_mut().enumerate() {
            *ok &= M::finite(&x[g], l) && largest[g].0[l] <= LARGEST_ANSWERED;
        }
    }
    set_computed(computed, &usable);
    Ok(())
}

/// The sensor parameters of a block as lanes, `p` in [`crate::run::linear_index`] order
/// (bias and `M` row-major, accelerometer then gyro); a row that cannot be run is left `false`
/// in `usable` and its lane computes with zeros.
#[inline(always)]
fn lane_parameters<const L: usize>(params: &[f64], usable: &mut [bool; L]) -> [V<L>; 24] {
    let mut p = [V::splat(0.0); 24];
    for (l, row) in params.chunks_exact(SENSOR_PARAMETERS).enumerate().take(L) {
        if let Some((accel, gyro)) = row_errors(row) {
            usable[l] = true;
            for (offset, e) in [(0, &accel), (12, &gyro)] {
                for i in 0..3 {
                    p[offset + i].0[l] = e.bias[i];
                    for j in 0..3 {
                        p[offset + 3 + 3 * i + j].0[l] = e.matrix[(i, j)];
                    }
                }
            }
        }
    }
    p
}

// ---------------------------------------------------------------------------------------------
// The nominal, integrated once for every row.

/// The nominal (true) solution of `base` along its step schedule, with the checks a run makes of
/// it (a rotation to [`ATTITUDE_DRIFT_LIMIT`], away from the Earth's centre, finite): `each` gets
/// every step, the four states RK4 evaluates in it and the output row it ends on; returns what
/// `each` made of the steps and the nominal at every output time (the start first). The RK4 step
/// is [`crate::model::rk4_step`]'s, written out to keep its stages (the same operations in the same order).
/// `T` is the size of a step's record, for the table's size limit.
fn nominal_pass<T>(
    base: &Problem,
    mut each: impl FnMut(&Step, &[NavState; 4], Option<usize>) -> T,
) -> Result<(Vec<T>, Vec<NavState>)> {
    let grid = base.validate()?;
    if grid.steps.saturating_mul(std::mem::size_of::<T>()) > MAX_TABLE_BYTES {
        return Err(SinsError::OutOfRange {
            field: "step_s".into(),
            value: base.step_s,
            reason: format!("{} steps exceed the batch engine's table", grid.steps),
        });
    }
    let gravity = base.gravity;
    let check = |t_s: f64, n: &NavState| -> Result<()> {
        check_attitude(t_s, &n.a)?;
        gravity.check_distance("the nominal position", t_s, &n.r_m)
    };
    // A nominal beyond [`LARGEST_ANSWERED`]: the single runs judge it (their sums may overflow).
    let too_large = |t_s: f64, n: &NavState| -> Result<()> {
        if n.r_m.amax().max(n.v_m_s.amax()).max(n.a.amax()) <= LARGEST_ANSWERED {
            Ok(())
        } else {
            Err(SinsError::Invalid {
                field: "batch".into(),
                reason: format!("the nominal passes {LARGEST_ANSWERED:e} at t = {t_s} s: left to single runs"),
            })
        }
    };
    let mut x = base.initial_state();
    check(grid.start_s, &x)?;
    too_large(grid.start_s, &x)?;
    let mut outputs = vec![x];
    let mut steps = Vec::with_capacity(grid.steps + 16);
    for_each_step(&grid, &base.flight, base.cancel.as_deref(), |step| {
        let (h, i) = (step.h_s, &step.inputs);
        let f = |x: &NavState, i: &BodyInputs| derivative(x, i, &gravity);
        let k1 = f(&x, &i[0]);
        let x2 = x.add_scaled(&k1, 0.5 * h);
        let k2 = f(&x2, &i[1]);
        let x3 = x.add_scaled(&k2, 0.5 * h);
        let k3 = f(&x3, &i[1]);
        let x4 = x.add_scaled(&k3, h);
        let k4 = f(&x4, &i[2]);
        let stages = [x, x2, x3, x4];
        x = x.add_scaled(&k1, h / 6.0).add_scaled(&k2, h / 3.0).add_scaled(&k3, h / 3.0).add_scaled(&k4, h / 6.0);
        if !x.is_finite() {
            return Err(SinsError::Diverged { t_s: step.end_s });
        }
        check(step.end_s, &x)?;
        too_large(step.end_s, &x)?;
        let row = step.output.then(|| {
            outputs.push(x);
            outputs.len() - 1
        });
        steps.push(each(step, &stages, row));
        Ok(())
    })?;
    Ok((steps, outputs))
}

/// Output row `row` of a step table kept as slot `slot_of[row]`, or none: how a table keeps only
/// some output times (the last alone for final values).
fn remap_slots<T>(steps: &mut [T], slot: impl Fn(&mut T) -> &mut Option<usize>, slot_of: &[Option<usize>]) {
    for step in steps {
        let s = slot(step);
        *s = s.and_then(|row| slot_of[row]);
    }
}

// ---------------------------------------------------------------------------------------------
// The linear model: superposed sensitivities.

/// What the linear batch keeps of one output time.
#[derive(Debug, Clone)]
struct LinearTime {
    /// The nominal attitude and its angles (9).
    a: Matrix3<f64>,
    angles_rad: Vector3<f64>,
    /// `(dV, dR, dA)` of the scenario's initial errors alone.
    initial: [f64; STATE_ROWS],
    /// `S`'s columns of the 24 sensor parameters, by state row.
    sensor: [[f64; 24]; STATE_ROWS],
}

/// Largest magnitude of a state component a lane answers for. A single run refuses a state whose
/// components' sum overflows (`is_finite` of [`NavState`] and of the error state), which finite
/// components below this cannot do; a larger one (a flight of 1e307 m/s^2, say) is the scalar
/// path's to judge.
pub const LARGEST_ANSWERED: f64 = 1e300;

/// Most bytes of per-time or per-step tables a batch keeps; a longer run takes the scalar path.
pub const MAX_TABLE_BYTES: usize = 1 << 30;

/// The final errors of the linear model (8) for many rows of sensor errors: `S p`, the
/// sensitivities of the scenario's nominal integrated once (module doc).
#[derive(Debug, Clone)]
pub struct SuperposedBatch {
    // (the superposition of the module doc)
    times: Vec<LinearTime>,
    extraction: AttitudeExtraction,
}

impl SuperposedBatch {
    /// The final errors of `base` (its own sensor errors play no part; its initial errors are every
    /// row's). The initial errors' part is the run of `base` without sensor errors itself, so a
    /// row without sensor errors is that run to the bit. Any gravity model: the sensitivities are
    /// integrated by the scalar code, and the rows only combine them.
    pub fn new(base: &Problem) -> Result<Self> {
        let mut p = base.clone();
        p.accelerometer = TriadErrors::ZERO;
        p.gyro = TriadErrors::ZERO;
        p.output_every = usize::MAX;
        let s = Sensitivity::compute(&p)?;
        let (nominal, e) = p.final_linear_state()?;
        let m = &s.matrices[s.last()];
        let initial = [e.dv_m_s.x, e.dv_m_s.y, e.dv_m_s.z, e.dr_m.x, e.dr_m.y, e.dr_m.z];
        let times = vec![LinearTime {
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

    /// The errors of every row of `params` (rows of [`SENSOR_PARAMETERS`]) into `out` (rows of
    /// `3 times()`); `computed[i]` is set true for each row answered, false for a row left to
    /// [`Problem::run_linear`] (which names what is wrong with it).
    pub fn run(&self, path: SimdPath, params: &[f64], out: BatchOut<'_>, computed: &mut [bool]) -> Result<()> {
        run_blocks(path, self, 3 * self.times(), params, out, computed)
    }
}

impl BlockKernel for SuperposedBatch {
    #[inline(always)]
    fn block<const L: usize>(
        &self,
        _first: usize,
        params: &[f64],
        out: &mut BatchOut<'_>,
        computed: &mut [bool],
    ) -> Result<()> {
        let mut usable = [[false; L]; GROUPS];
        let (p, groups) = group_parameters::<L>(params, &mut usable);
        let slots = self.times();
        for g in 0..groups {
            let (p, usable) = (&p[g], &mut usable[g]);
            let used = (computed.len() - g * L).min(L);
            for (slot, t) in self.times.iter().enumerate() {
                let mut x = [V::<L>::splat(0.0); STATE_ROWS];
                // dV and dR (rows 0..6) depend on all 24; dA (rows 6..15) on the gyro's 12 alone (the
                // accelerometer's columns of S are exactly zero there).
                for (i, xi) in x.iter_mut().enumerate() {
                    let first = if i < 6 { 0 } else { 12 };
                    let mut acc = V::splat(t.initial[i]);
                    for (coefficient, pj) in t.sensor[i].iter().zip(p).skip(first) {
                        acc = acc + *coefficient * *pj;
                    }
                    *xi = acc;
                }
                for (l, ok) in usable.iter_mut().enumerate().take(used) {
                    if *ok {
                        let e = |i: usize| x[i].0[l];
                        let da = Matrix3::new(e(6), e(7), e(8), e(9), e(10), e(11), e(12), e(13), e(14));
                        *ok = out.put(
                            g * L + l,
                            slots,
                            slot,
                            [
                                Vector3::new(e(3), e(4), e(5)),
                                Vector3::new(e(0), e(1), e(2)),
                                angle_errors_with(&t.a, &t.angles_rad, &da, self.extraction),
                                small_rotation(&t.a, &da),
                            ],
                        );
                    }
                }
            }
        }
        set_computed(computed, &usable);
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// The exact error: the SINS's navigation in lanes along a shared true solution.

/// One RK4 step as every row takes it.
#[derive(Debug, Clone, Copy)]
struct ExactStep {
    h_s: f64,
    /// The true `W`, `omega` at the step's start, middle and end.
    inputs: [BodyInputs; 3],
    end_s: f64,
    /// The output slot the step ends on, if any.
    slot: Option<usize>,
}

/// The exact error (docs/METHOD.md section 6) for many rows of sensor errors, along one true
/// solution integrated once.
#[derive(Debug, Clone)]
pub struct ExactBatch {
    steps: Vec<ExactStep>,
    /// The true state and its angles at each output slot.
    truth: Vec<(NavState, Vector3<f64>)>,
    /// Slot 0 is the start (not with `final_only`).
    start_kept: bool,
    /// The SINS's initial state, every row's.
    sins0: NavState,
    gravity: Gravity,
}

impl ExactBatch {
    /// The batch of `base` (its sensor errors play no part; its initial errors are every row's):
    /// the step schedule and the true solution, with the checks a run makes of it.
    pub fn new(base: &Problem, final_only: bool) -> Result<Self> {
        let (steps, outputs) = nominal_pass(base, |step, _, slot| ExactStep {
            h_s: step.h_s,
            inputs: step.inputs,
            end_s: step.end_s,
            slot,
        })?;
        let truth = outputs.iter().map(|x| (*x, angles_from_dcm(&x.a))).collect();
        let mut batch =
            Self { steps, truth, start_kept: true, sins0: base.erroneous_initial_state(), gravity: base.gravity };
        if final_only {
            // The last step ends the run and is always an output: keep it alone.
            batch.keep_outputs(&[batch.times() - 1]);
        }
        Ok(batch)
    }

    /// Keeps only the output rows `rows` (indices of the run's output times, increasing): they
    /// become the slots `0 .. rows.len()` of every row's output.
    pub fn keep_outputs(&mut self, rows: &[usize]) {
        let mut slot_of = vec![None; self.times()];
        for (slot, &row) in rows.iter().enumerate() {
            if let Some(s) = slot_of.get_mut(row) {
                *s = Some(slot);
            }
        }
        self.start_kept = self.start_kept && slot_of.first().copied().flatten() == Some(0);
        remap_slots(&mut self.steps, |s| &mut s.slot, &slot_of);
        self.truth = rows.iter().filter_map(|&row| self.truth.get(row).copied()).collect();
    }

    /// Output times per row.
    #[must_use]
    pub fn times(&self) -> usize {
        self.truth.len()
    }

    /// The exact errors of every row of `params` into `out`, as [`SuperposedBatch::run`] does; a row
    /// left `false` in `computed` is for [`Problem::run_nonlinear`]. `cancel` stops the batch
    /// within a window of steps ([`SinsError::Cancelled`]).
    pub fn run(
        &self,
        path: SimdPath,
        params: &[f64],
        out: BatchOut<'_>,
        computed: &mut [bool],
        cancel: Option<&AtomicBool>,
    ) -> Result<()> {
        let kernel = ExactKernel { batch: self, j2: self.gravity.j2_constant(), initial: None, cancel };
        run_blocks(path, &kernel, 3 * self.times(), params, out, computed)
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
        run_blocks(path, &kernel, 3 * self.times(), params, out, computed)
    }
}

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
    r: [V<L>; 3],
    v: [V<L>; 3],
    a: [V<L>; 9],
}

impl<const L: usize> NavLanes<L> {
    #[inline(always)]
    fn splat(n: &NavState) -> Self {
        Self {
            r: array!(3, |i| V::splat(n.r_m[i])),
            v: array!(3, |i| V::splat(n.v_m_s[i])),
            a: array!(9, |k| V::splat(n.a[(k / 3, k % 3)])),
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
            r: array!(3, |i| self.r[i] + h * k.r[i]),
            v: array!(3, |i| self.v[i] + h * k.v[i]),
            a: array!(9, |i| self.a[i] + h * k.a[i]),
        }
    }

    /// The right-hand side of (7) with measured `W`, `omega`, as [`derivative`] computes it.
    #[inline(always)]
    fn derivative(
        &self,
        accel: &[V<L>; 3],
        rate: &[V<L>; 3],
        gravity: &Gravity,
        j2: Option<(f64, Vector3<f64>)>,
    ) -> Self {
        let a = &self.a;
        let g = if gravity.mu_m3_s2 == 0.0 {
            [V::splat(0.0); 3]
        } else {
            let c = &gravity.earth_center_m;
            let rho: [V<L>; 3] = array!(3, |i| self.r[i] - V::splat(c[i]));
            let r2 = rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2];
            let k = V::splat(-gravity.mu_m3_s2) / (r2 * r2.sqrt());
            let point_mass = array!(3, |i| k * rho[i]);
            match j2 {
                None => point_mass,
                // Eq. (9.1) as `J2Local` evaluates it: u = rho / |rho|, zeta = u . e,
                // -(k/|rho|^4) ((1 - 5 zeta^2) u + 2 zeta e).
                Some((k_j2, e)) => {
                    let r = r2.sqrt();
                    let u: [V<L>; 3] = array!(3, |i| rho[i] / r);
                    let minus_k_r4 = V::splat(-k_j2) / (r2 * r2);
                    let zeta = u[0] * V::splat(e[0]) + u[1] * V::splat(e[1]) + u[2] * V::splat(e[2]);
                    let (along_u, along_e) = (V::splat(1.0) - V::splat(5.0) * zeta * zeta, V::splat(2.0) * zeta);
                    array!(3, |i| point_mass[i] + minus_k_r4 * (along_u * u[i] + along_e * V::splat(e[i])))
                }
            }
        };
        let (wx, wy, wz) = (rate[0], rate[1], rate[2]);
        Self {
            r: self.v,
            v: array!(3, |i| a[3 * i] * accel[0] + a[3 * i + 1] * accel[1] + a[3 * i + 2] * accel[2] + g[i]),
            // mul_skew: column j of A skew(w) is A (w x e_j).
            a: array!(9, |k| {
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
        let mut drift2 = V::splat(0.0);
        for j in 0..3 {
            for k in 0..3 {
                let ata = a[j] * a[k] + a[3 + j] * a[3 + k] + a[6 + j] * a[6 + k];
                let d = if j == k { ata - V::splat(1.0) } else { ata };
                drift2 = drift2 + d * d;
            }
        }
        let limit2 = 0.25 * ATTITUDE_DRIFT_LIMIT * ATTITUDE_DRIFT_LIMIT;
        let mut out: [bool; L] = array!(L, |l| drift2.0[l].is_nan() || drift2.0[l] > limit2);
        if gravity.mu_m3_s2 > 0.0 {
            let c = &gravity.earth_center_m;
            let rho: [V<L>; 3] = array!(3, |i| self.r[i] - V::splat(c[i]));
            let r2 = rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2];
            let min2 = gravity.min_distance_m().powi(2) * (1.0 + 1e-9);
            for (o, r2) in out.iter_mut().zip(r2.0) {
                *o |= r2.is_nan() || r2 <= min2;
            }
        }
        out
    }
}

/// The measured `x + (b + M x)` of one triad in lanes, as [`AffineError::error`] and
/// [`Problem::run_nonlinear`] compute it.
#[inline(always)]
fn measured<const L: usize>(x: &Vector3<f64>, bias: &[V<L>], matrix: &[V<L>]) -> [V<L>; 3] {
    array!(3, |i| {
        let mx =
            matrix[3 * i] * V::splat(x[0]) + matrix[3 * i + 1] * V::splat(x[1]) + matrix[3 * i + 2] * V::splat(x[2]);
        V::splat(x[i]) + (bias[i] + mx)
    })
}

impl SharedStep for ExactStep {
    #[inline(always)]
    fn start_s(&self) -> f64 {
        self.end_s - self.h_s
    }
    #[inline(always)]
    fn slot(&self) -> Option<usize> {
        self.slot
    }
}

impl LaneModel for ExactKernel<'_> {
    type Step = ExactStep;
    type State<const L: usize> = NavLanes<L>;

    fn steps(&self) -> &[ExactStep] {
        &self.batch.steps
    }
    fn start_kept(&self) -> bool {
        self.batch.start_kept
    }
    fn cancel(&self) -> Option<&AtomicBool> {
        self.cancel
    }

    #[inline(always)]
    fn initial<const L: usize>(&self, first: usize, used: usize) -> NavLanes<L> {
        let mut x = NavLanes::<L>::splat(&self.batch.sins0);
        if let Some(initial) = self.initial {
            for l in 0..used {
                x.set_lane(l, &initial[first + l]);
            }
        }
        x
    }

    #[inline(always)]
    fn advance<const L: usize>(&self, x: &NavLanes<L>, step: &ExactStep, p: &[V<L>; 24]) -> NavLanes<L> {
        let mut inputs = [([V::<L>::default(); 3], [V::<L>::default(); 3]); 3];
        for (m, i) in step.inputs.iter().enumerate() {
            inputs[m] = (measured(&i.accel_m_s2, &p[0..3], &p[3..12]), measured(&i.rate_rad_s, &p[12..15], &p[15..24]));
        }
        let (h, gravity, j2) = (step.h_s, &self.batch.gravity, self.j2);
        // `rk4_step`, its final sum (x + h/6 k1) + h/3 k2 + .. accumulated as each k comes (the
        // same operations in the same order, fewer live registers).
        let k = x.derivative(&inputs[0].0, &inputs[0].1, gravity, j2);
        let mut sum = x.add_scaled(&k, h / 6.0);
        let k = x.add_scaled(&k, 0.5 * h).derivative(&inputs[1].0, &inputs[1].1, gravity, j2);
        sum = sum.add_scaled(&k, h / 3.0);
        let k = x.add_scaled(&k, 0.5 * h).derivative(&inputs[1].0, &inputs[1].1, gravity, j2);
        sum = sum.add_scaled(&k, h / 3.0);
        let k = x.add_scaled(&k, h).derivative(&inputs[2].0, &inputs[2].1, gravity, j2);
        sum.add_scaled(&k, h / 6.0)
    }

    #[inline(always)]
    fn largest<const L: usize>(x: &NavLanes<L>, big: V<L>) -> V<L> {
        big.max_abs(&x.r).max_abs(&x.v).max_abs(&x.a)
    }

    #[inline(always)]
    fn check<const L: usize>(&self, x: &NavLanes<L>, usable: &mut [bool; L]) {
        for (ok, suspect) in usable.iter_mut().zip(x.suspect(&self.batch.gravity)) {
            *ok &= !suspect;
        }
    }

    #[inline(always)]
    fn finite<const L: usize>(x: &NavLanes<L>, l: usize) -> bool {
        x.lane(l).is_finite()
    }

    /// Scalar: angles and `log` per lane.
    fn output<const L: usize>(
        &self,
        out: &mut BatchOut<'_>,
        g: usize,
        used: usize,
        x: &NavLanes<L>,
        slot: usize,
        usable: &mut [bool; L],
    ) {
        let (truth, truth_angles) = &self.batch.truth[slot];
        for (l, ok) in usable.iter_mut().enumerate().take(used) {
            if *ok {
                let sins = x.lane(l);
                *ok = out.put(
                    g * L + l,
                    self.batch.times(),
                    slot,
                    [
                        sins.r_m - truth.r_m,
                        sins.v_m_s - truth.v_m_s,
                        angle_differences(&angles_from_dcm(&sins.a), truth_angles),
                        rotation_log(&(sins.a * truth.a.transpose())),
                    ],
                );
            }
        }
    }
}

impl BlockKernel for ExactKernel<'_> {
    #[inline(always)]
    fn block<const L: usize>(
        &self,
        first: usize,
        params: &[f64],
        out: &mut BatchOut<'_>,
        computed: &mut [bool],
    ) -> Result<()> {
        drive_lanes::<Self, L>(self, first, params, out, computed)
    }
}

// ---------------------------------------------------------------------------------------------
// The linear model integrated in lanes along the shared nominal.

/// The nominal at one RK4 stage, as the error model (8) uses it.
#[derive(Debug, Clone, Copy)]
struct NominalStage {
    a: Matrix3<f64>,
    /// `rho = R - c`, `|rho|^2` and `mu / |rho|^3` of [`Gravity::acceleration_and_error`].
    rho: Vector3<f64>,
    r2: f64,
    mu_r3: f64,
    /// The J2 part of `G dR` there, when the field has it.
    j2: Option<J2ErrorTerms>,
}

/// One RK4 step of the linear model as every row takes it.
#[derive(Debug, Clone, Copy)]
struct LinearStep {
    h_s: f64,
    end_s: f64,
    /// The true `W`, `omega` at the step's start, middle and end.
    inputs: [BodyInputs; 3],
    /// The nominal at the four stages RK4 evaluates.
    stages: [NominalStage; 4],
    slot: Option<usize>,
}

/// The linear model (8) for many rows of sensor errors, integrated in lanes: the nominal's stages
/// of every step computed once, each row's error state advanced by the operations of
/// [`Problem::run_linear`] in its order, so that a row equals its single run bit for bit.
#[derive(Debug, Clone)]
pub struct LinearBatch {
    steps: Vec<LinearStep>,
    /// The nominal attitude and its angles at each output slot.
    outputs: Vec<(Matrix3<f64>, Vector3<f64>)>,
    start_kept: bool,
    /// The initial error state `(dV0, dR0, dA0)`, every row's.
    error0: crate::model::ErrorState,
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
        let (mut steps, nominal) = nominal_pass(base, |step, stages, slot| LinearStep {
            h_s: step.h_s,
            end_s: step.end_s,
            inputs: step.inputs,
            stages: [stage(&stages[0]), stage(&stages[1]), stage(&stages[2]), stage(&stages[3])],
            slot,
        })?;
        let mut outputs: Vec<_> = nominal.iter().map(|x| (x.a, angles_from_dcm(&x.a))).collect();
        if final_only {
            // The last step ends the run and is always an output: keep it alone.
            let last = outputs.len() - 1;
            let slot_of: Vec<Option<usize>> = (0..outputs.len()).map(|row| (row == last).then_some(0)).collect();
            remap_slots(&mut steps, |s| &mut s.slot, &slot_of);
            outputs = vec![outputs[last]];
        }
        Ok(Self {
            steps,
            outputs,
            start_kept: !final_only,
            error0: base.initial_error_state(),
            gravity_on: gravity.mu_m3_s2 != 0.0,
            extraction: base.attitude_extraction,
        })
    }

    /// Output times per row.
    #[must_use]
    pub fn times(&self) -> usize {
        self.outputs.len()
    }

    /// The linear errors of every row of `params` into `out`, as [`SuperposedBatch::run`] does; a
    /// row left `false` in `computed` is for [`Problem::run_linear`]. `cancel` stops the batch
    /// within a window of steps ([`SinsError::Cancelled`]).
    pub fn run(
        &self,
        path: SimdPath,
        params: &[f64],
        out: BatchOut<'_>,
        computed: &mut [bool],
        cancel: Option<&AtomicBool>,
    ) -> Result<()> {
        run_blocks(path, &LinearKernel { batch: self, cancel }, 3 * self.times(), params, out, computed)
    }
}

struct LinearKernel<'a> {
    batch: &'a LinearBatch,
    cancel: Option<&'a AtomicBool>,
}

/// `L` runs' error states of (8): `dV`, `dR`, `dA` (row-major).
#[derive(Clone, Copy)]
struct ErrorLanes<const L: usize> {
    dv: [V<L>; 3],
    dr: [V<L>; 3],
    da: [V<L>; 9],
}

impl<const L: usize> ErrorLanes<L> {
    #[inline(always)]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        Self {
            dv: array!(3, |i| self.dv[i] + h * k.dv[i]),
            dr: array!(3, |i| self.dr[i] + h * k.dr[i]),
            da: array!(9, |i| self.da[i] + h * k.da[i]),
        }
    }

    /// The right-hand side of (8) at one stage, as [`crate::model::error_derivative`] computes it:
    /// `A dW + dA W + G dR`, `dV`, `A skew(d omega) + dA skew(omega)`.
    #[inline(always)]
    fn derivative(&self, s: &NominalStage, truth: &BodyInputs, de: &([V<L>; 3], [V<L>; 3]), gravity_on: bool) -> Self {
        let (a, da, (accel_error, rate_error)) = (&s.a, &self.da, de);
        let (w, omega) = (&truth.accel_m_s2, &truth.rate_rad_s);
        let dg: [V<L>; 3] = if gravity_on {
            let dot = s.rho[0] * self.dr[0] + s.rho[1] * self.dr[1] + s.rho[2] * self.dr[2];
            let k = V::splat(3.0) * dot;
            let k = k / V::splat(s.r2);
            let point_mass = array!(3, |i| s.mu_r3 * (s.rho[i] * k - self.dr[i]));
            match &s.j2 {
                None => point_mass,
                // Eq. (9.2) applied to dR as `J2ErrorTerms::apply` does.
                Some(j) => {
                    let dr = &self.dr;
                    let u_dr = V::splat(j.u[0]) * dr[0] + V::splat(j.u[1]) * dr[1] + V::splat(j.u[2]) * dr[2];
                    let e_dr = V::splat(j.e[0]) * dr[0] + V::splat(j.e[1]) * dr[1] + V::splat(j.e[2]) * dr[2];
                    let along_u = V::splat(j.u_factor) * u_dr - V::splat(j.ten_zeta) * e_dr;
                    let along_e = V::splat(2.0) * e_dr - V::splat(j.ten_zeta) * u_dr;
                    array!(3, |i| {
                        let bracket =
                            (V::splat(j.dr_factor) * dr[i] + along_u * V::splat(j.u[i])) + along_e * V::splat(j.e[i]);
                        point_mass[i] + V::splat(j.minus_k_r5) * bracket
                    })
                }
            }
        } else {
            [V::splat(0.0); 3]
        };
        Self {
            dv: array!(3, |i| {
                let a_de = a[(i, 0)] * accel_error[0] + a[(i, 1)] * accel_error[1] + a[(i, 2)] * accel_error[2];
                let da_w = da[3 * i] * V::splat(w[0]) + da[3 * i + 1] * V::splat(w[1]) + da[3 * i + 2] * V::splat(w[2]);
                a_de + da_w + dg[i]
            }),
            dr: self.dv,
            da: array!(9, |k| {
                let (i, j) = (k / 3, k % 3);
                let (d0, d1, d2) = (da[3 * i], da[3 * i + 1], da[3 * i + 2]);
                let (a0, a1, a2) = (a[(i, 0)], a[(i, 1)], a[(i, 2)]);
                let (ex, ey, ez) = (rate_error[0], rate_error[1], rate_error[2]);
                // mul_skew(A, d omega) + mul_skew(dA, omega), column j.
                match j {
                    0 => (a1 * ez - a2 * ey) + (d1 * V::splat(omega[2]) - d2 * V::splat(omega[1])),
                    1 => (a2 * ex - a0 * ez) + (d2 * V::splat(omega[0]) - d0 * V::splat(omega[2])),
                    _ => (a0 * ey - a1 * ex) + (d0 * V::splat(omega[1]) - d1 * V::splat(omega[0])),
                }
            }),
        }
    }
}

/// The error `b + M x` of one triad in lanes, as [`AffineError::error`] computes it.
#[inline(always)]
fn sensor_error<const L: usize>(x: &Vector3<f64>, bias: &[V<L>], matrix: &[V<L>]) -> [V<L>; 3] {
    array!(3, |i| {
        bias[i]
            + (matrix[3 * i] * V::splat(x[0]) + matrix[3 * i + 1] * V::splat(x[1]) + matrix[3 * i + 2] * V::splat(x[2]))
    })
}

impl SharedStep for LinearStep {
    #[inline(always)]
    fn start_s(&self) -> f64 {
        self.end_s - self.h_s
    }
    #[inline(always)]
    fn slot(&self) -> Option<usize> {
        self.slot
    }
}

impl LaneModel for LinearKernel<'_> {
    type Step = LinearStep;
    type State<const L: usize> = ErrorLanes<L>;

    fn steps(&self) -> &[LinearStep] {
        &self.batch.steps
    }
    fn start_kept(&self) -> bool {
        self.batch.start_kept
    }
    fn cancel(&self) -> Option<&AtomicBool> {
        self.cancel
    }

    #[inline(always)]
    fn initial<const L: usize>(&self, _first: usize, _used: usize) -> ErrorLanes<L> {
        let e0 = &self.batch.error0;
        ErrorLanes {
            dv: array!(3, |i| V::splat(e0.dv_m_s[i])),
            dr: array!(3, |i| V::splat(e0.dr_m[i])),
            da: array!(9, |k| V::splat(e0.da[(k / 3, k % 3)])),
        }
    }

    #[inline(always)]
    fn advance<const L: usize>(&self, x: &ErrorLanes<L>, step: &LinearStep, p: &[V<L>; 24]) -> ErrorLanes<L> {
        let mut errors = [([V::<L>::default(); 3], [V::<L>::default(); 3]); 3];
        for (m, i) in step.inputs.iter().enumerate() {
            errors[m] =
                (sensor_error(&i.accel_m_s2, &p[0..3], &p[3..12]), sensor_error(&i.rate_rad_s, &p[12..15], &p[15..24]));
        }
        let (h, st, i, on) = (step.h_s, &step.stages, &step.inputs, self.batch.gravity_on);
        // `rk4_step`, its final sum accumulated as each k comes (as in the exact kernel).
        let k = x.derivative(&st[0], &i[0], &errors[0], on);
        let mut sum = x.add_scaled(&k, h / 6.0);
        let k = x.add_scaled(&k, 0.5 * h).derivative(&st[1], &i[1], &errors[1], on);
        sum = sum.add_scaled(&k, h / 3.0);
        let k = x.add_scaled(&k, 0.5 * h).derivative(&st[2], &i[1], &errors[1], on);
        sum = sum.add_scaled(&k, h / 3.0);
        let k = x.add_scaled(&k, h).derivative(&st[3], &i[2], &errors[2], on);
        sum.add_scaled(&k, h / 6.0)
    }

    #[inline(always)]
    fn largest<const L: usize>(x: &ErrorLanes<L>, big: V<L>) -> V<L> {
        big.max_abs(&x.dv).max_abs(&x.dr).max_abs(&x.da)
    }

    /// The linear model has no state a run refuses on the way: a row that diverged is not finite
    /// at the end (inf and NaN persist through (8)).
    #[inline(always)]
    fn check<const L: usize>(&self, _x: &ErrorLanes<L>, _usable: &mut [bool; L]) {}

    #[inline(always)]
    fn finite<const L: usize>(x: &ErrorLanes<L>, l: usize) -> bool {
        [&x.dv[..], &x.dr[..], &x.da[..]].iter().all(|v| v.iter().all(|c| c.0[l].is_finite()))
    }

    /// Scalar: the angles (9) per lane.
    fn output<const L: usize>(
        &self,
        out: &mut BatchOut<'_>,
        g: usize,
        used: usize,
        x: &ErrorLanes<L>,
        slot: usize,
        usable: &mut [bool; L],
    ) {
        let b = self.batch;
        let (a, angles) = &b.outputs[slot];
        for (l, ok) in usable.iter_mut().enumerate().take(used) {
            if *ok {
                let d = |k: usize| x.da[k].0[l];
                let da = Matrix3::new(d(0), d(1), d(2), d(3), d(4), d(5), d(6), d(7), d(8));
                *ok = out.put(
                    g * L + l,
                    b.times(),
                    slot,
                    [
                        Vector3::new(x.dr[0].0[l], x.dr[1].0[l], x.dr[2].0[l]),
                        Vector3::new(x.dv[0].0[l], x.dv[1].0[l], x.dv[2].0[l]),
                        angle_errors_with(a, angles, &da, b.extraction),
                        small_rotation(a, &da),
                    ],
                );
            }
        }
    }
}

impl BlockKernel for LinearKernel<'_> {
    #[inline(always)]
    fn block<const L: usize>(
        &self,
        first: usize,
        params: &[f64],
        out: &mut BatchOut<'_>,
        computed: &mut [bool],
    ) -> Result<()> {
        drive_lanes::<Self, L>(self, first, params, out, computed)
    }
}
