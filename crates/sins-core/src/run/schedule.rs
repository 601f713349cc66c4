//! The step schedule of a run: the fixed RK4 steps (the last one shorter where the duration is not
//! a whole number of steps), the flight's inputs at each step's start, middle and end read once, the
//! output times, and the loop every integration of the nominal shares, with its checks (cancel,
//! finite state, the attitude's drift from a rotation).
use crate::error::{Result, SinsError};
use crate::flight::Flight;
use crate::model::BodyInputs;
use crate::model::{rk4_step, OdeState};
use crate::run::Grid;
use nalgebra::Matrix3;
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest `|A^T A - I|` of the integrated attitude accepted at an output time. A sound step keeps
/// it near 1e-12; past this the rotation itself is wrong, not merely inaccurate.
pub const ATTITUDE_DRIFT_LIMIT: f64 = 1e-3;

/// [`SinsError::StepTooLarge`] when the integrated `a` has drifted from a rotation.
pub(crate) fn check_attitude(t_s: f64, a: &Matrix3<f64>) -> Result<()> {
    let orthogonality_error = crate::model::orthogonality_error(a);
    // Written so that a NaN drift is refused too.
    if orthogonality_error <= ATTITUDE_DRIFT_LIMIT {
        Ok(())
    } else {
        Err(SinsError::StepTooLarge { t_s, orthogonality_error })
    }
}

/// How often a run looks at [`Problem::cancel`](crate::run::Problem::cancel), in steps (a relaxed atomic load each time).
pub const CANCEL_CHECK_STEPS: usize = 1024;

/// One RK4 step of a run's schedule: from `from_s` over `h_s` to `end_s`, with the inputs at its
/// start, middle and end, and whether `end_s` is an output time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Step {
    /// Length, s (exactly the one the step is taken with).
    pub h_s: f64,
    /// Its end, s.
    pub end_s: f64,
    /// The flight's inputs at `from`, `from + h/2`, `from + h`.
    pub inputs: [BodyInputs; 3],
    /// True when `end_s` is an output time.
    pub output: bool,
}

/// The steps of a run in order: the grid's steps, each split at a discontinuity of the inputs (a
/// segment boundary) inside it, since RK4 across a jump is only first order; a split point is not
/// an output time. `each` may refuse a step (with the time). `cancel`, when set, stops the run
/// within [`CANCEL_CHECK_STEPS`] steps. Every run, single or batch, takes exactly these steps.
pub(crate) fn for_each_step(
    grid: &Grid,
    flight: &Flight,
    cancel: Option<&AtomicBool>,
    mut each: impl FnMut(&Step) -> Result<()>,
) -> Result<()> {
    let (mut cursor, mut boundary_cursor) = (0, 0);
    for k in 0..grid.steps {
        if k % CANCEL_CHECK_STEPS == 0 && cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(SinsError::Cancelled { t_s: grid.time_s(k) });
        }
        let t_s = grid.time_s(k);
        let mut h = if k + 1 == grid.steps { grid.last_step_s } else { grid.step_s };
        let end_s = t_s + h;
        let mut from_s = t_s;
        while let Some(boundary_s) = flight.discontinuity_within(&mut boundary_cursor, from_s, end_s) {
            let h_s = boundary_s - from_s;
            let inputs = flight.step_inputs(&mut cursor, from_s, h_s);
            each(&Step { h_s, end_s: boundary_s, inputs, output: false })?;
            from_s = boundary_s;
            // Only a split step's remainder is recomputed: `(t + h) - t` need not equal `h`.
            h = end_s - from_s;
        }
        let inputs = flight.step_inputs(&mut cursor, from_s, h);
        each(&Step { h_s: h, end_s, inputs, output: (k + 1) % grid.output_every == 0 || k + 1 == grid.steps })?;
    }
    Ok(())
}

/// The fixed-step loop shared by every run: RK4 over the steps of [`for_each_step`], a finiteness
/// check after each (an error naming the time, never NaN in the output), and `record` after every
/// step with the inputs there and whether the time is an output time (it may refuse a sample, with
/// the time): maxima and checks see every step, whatever `output_every` keeps, split points
/// included. `prepare` turns the flight's inputs at each of a step's three times into what `f`
/// needs (the sensor errors, say), once per time and in time order.
#[allow(clippy::too_many_arguments)]
pub(crate) fn integrate<S: OdeState, I>(
    grid: &Grid,
    flight: &Flight,
    x0: S,
    prepare: impl Fn(&BodyInputs) -> I,
    f: impl Fn(&S, &I) -> S,
    is_finite: impl Fn(&S) -> bool,
    cancel: Option<&AtomicBool>,
    record: impl FnMut(f64, &S, &BodyInputs, bool) -> Result<()>,
) -> Result<S> {
    let rk4 = |x: &mut S, step: &Step| {
        let [i0, i1, i2] = &step.inputs;
        *x = rk4_step(x, step.h_s, &[prepare(i0), prepare(i1), prepare(i2)], &f);
    };
    integrate_with(grid, flight, x0, rk4, is_finite, cancel, record)
}

/// [`integrate`] with the step itself given: `step(x, step)` advances `x` over one step of the
/// schedule (the linear run's fused RK4 step, [`crate::model::joint_rk4_step`]).
pub(crate) fn integrate_with<S>(
    grid: &Grid,
    flight: &Flight,
    x0: S,
    mut advance: impl FnMut(&mut S, &Step),
    is_finite: impl Fn(&S) -> bool,
    cancel: Option<&AtomicBool>,
    mut record: impl FnMut(f64, &S, &BodyInputs, bool) -> Result<()>,
) -> Result<S> {
    let mut x = x0;
    record(grid.start_s, &x, &flight.sample(grid.start_s), true)?;
    for_each_step(grid, flight, cancel, |step| {
        advance(&mut x, step);
        if !is_finite(&x) {
            return Err(SinsError::Diverged { t_s: step.end_s });
        }
        record(step.end_s, &x, &step.inputs[2], step.output)
    })?;
    Ok(x)
}
