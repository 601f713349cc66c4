//! The batch engine: many runs of one scenario that differ only in their sensor errors (one row of
//! [`SENSOR_PARAMETERS`] SI numbers each), computed together. The models are those of
//! docs/METHOD.md: the linear model (8) of section 4 and the exact error of section 6; section 9
//! states what a J2 batch is checked to equal.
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
//! - [`ExactBatch`], the exact error: the true solution integrated once, the SINS's navigation
//!   equations (7) with each row's measured inputs in the lanes, with the checks of
//!   [`Problem::run_nonlinear`] at every step.
//!
//! A lane that fails a check, or whose result is not finite, is not an answer: the row is left
//! to the scalar reference ([`Problem::run_linear`], [`Problem::run_nonlinear`]), which gives
//! the result or the error naming the time, exactly as a single run does.
//!
//! The files, each using only those before it: `lanes.rs` (the lane vector and its arithmetic),
//! `dispatch.rs` ([`SimdPath`], [`BatchOut`], the blocks handed to a kernel compiled per path),
//! `sensor_lanes.rs` (a block's sensor errors in lanes), `schedule.rs` (the shared step table and
//! the nominal integrated once), `lane_model.rs` (a model integrated in lanes along that table:
//! the RK4 step and the block driver), `superposed.rs`, `linear.rs`, `exact.rs`.
//!
//! [`SENSOR_PARAMETERS`]: crate::run::SENSOR_PARAMETERS
//! [`Problem::run_linear`]: crate::run::Problem::run_linear
//! [`Problem::run_nonlinear`]: crate::run::Problem::run_nonlinear
// The lane operations must be inlined into the `#[target_feature]` functions to be compiled with
// those features; `inline` is only a hint.
#![allow(clippy::inline_always)]

mod dispatch;
mod exact;
mod lane_model;
mod lanes;
mod linear;
mod schedule;
mod sensor_lanes;
mod superposed;

pub use dispatch::{BatchOut, SimdPath};
pub use exact::ExactBatch;
pub use linear::LinearBatch;
pub use schedule::{LARGEST_ANSWERED, MAX_TABLE_BYTES};
pub use superposed::SuperposedBatch;
