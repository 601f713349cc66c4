//! What every row of a batch shares: the step schedule of the base scenario with its true inputs,
//! and the nominal (true) solution integrated once along it, with the checks a single run makes of
//! it; which of the run's output times a batch keeps.
use crate::error::{Result, SinsError};
use crate::model::{derivative, BodyInputs, Gravity, NavState, OdeState};
use crate::run::{check_attitude, for_each_step, Problem, Step};

/// Largest magnitude of a state component a lane answers for. A single run refuses a state whose
/// components' sum overflows (`is_finite` of [`NavState`] and of the error state), which finite
/// components below this cannot do; a larger one (a flight of 1e307 m/s^2, say) is the scalar
/// path's to judge.
pub const LARGEST_ANSWERED: f64 = 1e300;

/// Most bytes of per-time or per-step tables a batch keeps; a longer run takes the scalar path.
pub const MAX_TABLE_BYTES: usize = 1 << 30;

/// One RK4 step as every row takes it, with what a model keeps of the nominal in it (`N`: the
/// linear model's four stages, nothing for the exact error).
#[derive(Debug, Clone, Copy)]
pub(super) struct TableStep<N> {
    pub(super) h_s: f64,
    pub(super) end_s: f64,
    /// The true `W`, `omega` at the step's start, middle and end.
    pub(super) inputs: [BodyInputs; 3],
    /// The output slot the step ends on, if any.
    pub(super) slot: Option<usize>,
    pub(super) nominal: N,
}

impl<N> TableStep<N> {
    #[inline(always)]
    pub(super) fn start_s(&self) -> f64 {
        self.end_s - self.h_s
    }

    /// The true inputs RK4 stage `stage` (0 .. 4) takes: the start's, the middle's twice, the
    /// end's.
    #[inline(always)]
    pub(super) fn stage_inputs(&self, stage: usize) -> &BodyInputs {
        &self.inputs[[0, 1, 1, 2][stage]]
    }
}

/// The shared table of a batch: every step (`N` of the nominal in each) and, per output slot, what
/// the outputs need of the nominal there (`S`).
#[derive(Debug, Clone)]
pub(super) struct StepTable<N, S> {
    pub(super) steps: Vec<TableStep<N>>,
    pub(super) slots: Vec<S>,
    /// Slot 0 is the start.
    pub(super) start_kept: bool,
}

impl<N, S> StepTable<N, S> {
    /// The table of `base`: its nominal integrated along the step schedule ([`integrate_nominal`]),
    /// `nominal` of the four states RK4 evaluates in each step, `slot` of the state at each output
    /// time (the start first).
    pub(super) fn new(
        base: &Problem,
        nominal: impl Fn(&[NavState; 4]) -> N,
        slot: impl Fn(&NavState) -> S,
    ) -> Result<Self> {
        let (steps, outputs) = integrate_nominal(base, |step, stages, slot| TableStep {
            h_s: step.h_s,
            end_s: step.end_s,
            inputs: step.inputs,
            slot,
            nominal: nominal(stages),
        })?;
        Ok(Self { steps, slots: outputs.iter().map(slot).collect(), start_kept: true })
    }

    /// Output slots per row.
    pub(super) fn slots_per_row(&self) -> usize {
        self.slots.len()
    }

    /// Keeps only the output rows `rows` (indices of the run's output times, increasing): they
    /// become the slots `0 .. rows.len()`.
    pub(super) fn keep_outputs(&mut self, rows: &[usize])
    where
        S: Copy,
    {
        let mut slot_of = vec![None; self.slots_per_row()];
        for (slot, &row) in rows.iter().enumerate() {
            if let Some(s) = slot_of.get_mut(row) {
                *s = Some(slot);
            }
        }
        self.start_kept = self.start_kept && slot_of.first().copied().flatten() == Some(0);
        for step in &mut self.steps {
            step.slot = step.slot.and_then(|row| slot_of[row]);
        }
        self.slots = rows.iter().filter_map(|&row| self.slots.get(row).copied()).collect();
    }

    /// Keeps the last output time alone (the last step ends the run and is always an output).
    pub(super) fn keep_final(&mut self)
    where
        S: Copy,
    {
        self.keep_outputs(&[self.slots_per_row() - 1]);
    }
}

/// The nominal (true) solution of `base` along its step schedule, with the checks a run makes of
/// it (a rotation to [`crate::run::ATTITUDE_DRIFT_LIMIT`], away from the Earth's centre, finite):
/// `each` gets every step, the four states RK4 evaluates in it and the output row it ends on;
/// returns what `each` made of the steps and the nominal at every output time (the start first).
/// `T` is the size of a step's record, for the table's size limit.
fn integrate_nominal<T>(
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
        gravity.check_distance("the nominal position", t_s, &n.r_m)?;
        // A nominal beyond [`LARGEST_ANSWERED`]: the single runs judge it (their sums may overflow).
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
    let mut outputs = vec![x];
    let mut steps = Vec::with_capacity(grid.steps + 16);
    for_each_step(&grid, &base.flight, base.cancel.as_deref(), |step| {
        let stages;
        (x, stages) = rk4_step_with_stages(&x, step, &gravity);
        if !x.is_finite() {
            return Err(SinsError::Diverged { t_s: step.end_s });
        }
        check(step.end_s, &x)?;
        let row = step.output.then(|| {
            outputs.push(x);
            outputs.len() - 1
        });
        steps.push(each(step, &stages, row));
        Ok(())
    })?;
    Ok((steps, outputs))
}

/// [`crate::model::rk4_step`] of the navigation equations (7) over `step`, written out to keep the
/// four states it evaluates (the same operations in the same order): the state at the step's end
/// and those four.
#[inline]
fn rk4_step_with_stages(x: &NavState, step: &Step, gravity: &Gravity) -> (NavState, [NavState; 4]) {
    let (h, i) = (step.h_s, &step.inputs);
    let f = |x: &NavState, i: &BodyInputs| derivative(x, i, gravity);
    let k1 = f(x, &i[0]);
    let x2 = x.add_scaled(&k1, 0.5 * h);
    let k2 = f(&x2, &i[1]);
    let x3 = x.add_scaled(&k2, 0.5 * h);
    let k3 = f(&x3, &i[1]);
    let x4 = x.add_scaled(&k3, h);
    let k4 = f(&x4, &i[2]);
    let end = x.add_scaled(&k1, h / 6.0).add_scaled(&k2, h / 3.0).add_scaled(&k3, h / 3.0).add_scaled(&k4, h / 6.0);
    (end, [*x, x2, x3, x4])
}
