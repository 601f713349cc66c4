//! A model integrated per row in lanes along the shared table: the linear model's error state
//! (`linear.rs`) or the SINS's navigation state of the exact error (`exact.rs`). A block's lane
//! groups walk the steps a window at a time, each step one RK4 step of every lane, each lane
//! checked and output as its single run would be.
use super::dispatch::{mark_computed, BatchOut, BlockKernel, LANE_GROUPS_PER_BLOCK};
use super::lanes::Lanes;
use super::schedule::{TableStep, LARGEST_ANSWERED};
use super::sensor_lanes::{block_sensor_lanes, InputLanes, SensorLanes};
use crate::error::{Result, SinsError};
use crate::model::BodyInputs;
use nalgebra::Vector3;
use std::sync::atomic::{AtomicBool, Ordering};

/// Steps per window (a few tens of KB of table), which every lane group of a block takes in turn
/// while the window stays in cache ([`LANE_GROUPS_PER_BLOCK`]).
const STEPS_PER_WINDOW: usize = 64;

/// A model integrated per row in lanes along a shared table ([`integrate_block`]).
pub(super) trait LaneModel: Sync {
    /// What a step of the table keeps of the nominal.
    type Nominal;
    /// The state of `L` rows.
    type State<const L: usize>: Copy;

    fn steps(&self) -> &[TableStep<Self::Nominal>];
    /// Whether output slot 0 is the start.
    fn start_kept(&self) -> bool;
    /// Output slots per row.
    fn slots_per_row(&self) -> usize;
    fn cancel(&self) -> Option<&AtomicBool>;
    /// The initial state of the `used` rows `first ..` of a group.
    fn initial_state<const L: usize>(&self, first: usize, used: usize) -> Self::State<L>;
    /// What the right-hand side takes of the rows' sensors at one RK4 time with true inputs
    /// `truth`: the sensor errors (the linear model) or the measured inputs (the exact error).
    fn drive<const L: usize>(sensors: &SensorLanes<L>, truth: &BodyInputs) -> InputLanes<L>;
    /// `x + h k`.
    fn add_scaled<const L: usize>(x: &Self::State<L>, k: &Self::State<L>, h: f64) -> Self::State<L>;
    /// The right-hand side at RK4 stage `stage` (0 .. 4) of `step`, `driven` at the stage's time.
    fn derivative<const L: usize>(
        &self,
        x: &Self::State<L>,
        step: &TableStep<Self::Nominal>,
        stage: usize,
        driven: &InputLanes<L>,
    ) -> Self::State<L>;
    /// `big` and the largest `|component|` of `x`, per lane.
    fn largest<const L: usize>(x: &Self::State<L>, big: Lanes<L>) -> Lanes<L>;
    /// Clears the lanes of `usable` whose state a single run would refuse at this step.
    fn clear_refused<const L: usize>(&self, x: &Self::State<L>, usable: &mut [bool; L]);
    /// Whether lane `l` of the final state is finite as a single run checks it.
    fn lane_is_finite<const L: usize>(x: &Self::State<L>, l: usize) -> bool;
    /// Lane `l`'s errors `(dR, dV, angle errors, phi)` at output `slot` (scalar code).
    fn lane_errors<const L: usize>(&self, x: &Self::State<L>, l: usize, slot: usize) -> [Vector3<f64>; 4];
}

/// `x` advanced over `step` by [`crate::model::rk4_step`], its final sum `(x + h/6 k1) + h/3 k2 +
/// ..` accumulated as each `k` comes (the same operations in the same order, fewer live
/// registers); the inputs driven once per distinct time (start, middle, end), as a run does.
#[inline(always)]
fn rk4_step_lanes<M: LaneModel, const L: usize>(
    model: &M,
    x: &M::State<L>,
    step: &TableStep<M::Nominal>,
    sensors: &SensorLanes<L>,
) -> M::State<L> {
    let i = &step.inputs;
    let driven = [M::drive(sensors, &i[0]), M::drive(sensors, &i[1]), M::drive(sensors, &i[2])];
    let h = step.h_s;
    let k = model.derivative(x, step, 0, &driven[0]);
    let mut sum = M::add_scaled(x, &k, h / 6.0);
    let k = model.derivative(&M::add_scaled(x, &k, 0.5 * h), step, 1, &driven[1]);
    sum = M::add_scaled(&sum, &k, h / 3.0);
    let k = model.derivative(&M::add_scaled(x, &k, 0.5 * h), step, 2, &driven[1]);
    sum = M::add_scaled(&sum, &k, h / 3.0);
    let k = model.derivative(&M::add_scaled(x, &k, h), step, 3, &driven[2]);
    M::add_scaled(&sum, &k, h / 6.0)
}

/// [`SinsError::Cancelled`] at `start_s`, the start of a window, if `cancel` is set.
#[inline(always)]
fn check_cancelled(cancel: Option<&AtomicBool>, start_s: f64) -> Result<()> {
    if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
        Err(SinsError::Cancelled { t_s: start_s })
    } else {
        Ok(())
    }
}

/// Writes group `g`'s `used` lanes of `x` at output `slot` ([`BatchOut::write_group`]).
#[inline(always)]
fn write_slot<M: LaneModel, const L: usize>(
    model: &M,
    out: &mut BatchOut<'_>,
    (g, used): (usize, usize),
    x: &M::State<L>,
    slot: usize,
    usable: &mut [bool; L],
) {
    out.write_group(g, used, model.slots_per_row(), slot, usable, |l| model.lane_errors(x, l, slot));
}

/// A block of rows `first ..` of a [`LaneModel`]: groups of `L` lanes walk the schedule a window
/// of [`STEPS_PER_WINDOW`] steps at a time (the window's part of the shared table stays in cache),
/// each lane checked and output as its single run would be; at the end a lane that is not finite,
/// or that passed [`LARGEST_ANSWERED`], is left to the scalar path.
#[inline(always)]
fn integrate_block<M: LaneModel, const L: usize>(
    model: &M,
    first: usize,
    params: &[f64],
    out: &mut BatchOut<'_>,
    computed: &mut [bool],
) -> Result<()> {
    let mut usable = [[false; L]; LANE_GROUPS_PER_BLOCK];
    let (sensors, groups) = block_sensor_lanes::<L>(params, &mut usable);
    let used = |g: usize| (computed.len() - g * L).min(L);
    // No closures here (`std::array::from_fn`): they are not inlined into the target-feature
    // functions, whose code would then be the baseline's.
    let mut x = [model.initial_state::<L>(first, used(0)); LANE_GROUPS_PER_BLOCK];
    let mut largest = [Lanes::<L>::splat(0.0); LANE_GROUPS_PER_BLOCK];
    for g in 0..groups {
        x[g] = model.initial_state(first + g * L, used(g));
        largest[g] = M::largest(&x[g], largest[g]);
        model.clear_refused(&x[g], &mut usable[g]);
        if model.start_kept() {
            write_slot(model, out, (g, used(g)), &x[g], 0, &mut usable[g]);
        }
    }
    for window in model.steps().chunks(STEPS_PER_WINDOW) {
        check_cancelled(model.cancel(), window[0].start_s())?;
        for g in 0..groups {
            let (sensors, mut xg, mut big) = (&sensors[g], x[g], largest[g]);
            for step in window {
                xg = rk4_step_lanes(model, &xg, step, sensors);
                big = M::largest(&xg, big);
                model.clear_refused(&xg, &mut usable[g]);
                if let Some(slot) = step.slot {
                    write_slot(model, out, (g, used(g)), &xg, slot, &mut usable[g]);
                }
            }
            (x[g], largest[g]) = (xg, big);
        }
    }
    for g in 0..groups {
        for (l, ok) in usable[g].iter_mut().enumerate() {
            *ok &= M::lane_is_finite(&x[g], l) && largest[g].0[l] <= LARGEST_ANSWERED;
        }
    }
    mark_computed(computed, &usable);
    Ok(())
}

impl<M: LaneModel> BlockKernel for M {
    #[inline(always)]
    fn answer_block<const L: usize>(
        &self,
        first: usize,
        params: &[f64],
        out: &mut BatchOut<'_>,
        computed: &mut [bool],
    ) -> Result<()> {
        integrate_block::<M, L>(self, first, params, out, computed)
    }
}
