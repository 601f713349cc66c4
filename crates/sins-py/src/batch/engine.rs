//! How the rows of `sins.run_batch` run: the `Job` they share, the `Engine` of `sins_core::batch`
//! that runs them in SIMD lanes along one nominal, and the scalar path (one run per row) for the
//! rows it leaves.
use crate::{guarded, parameter_names, Method};
use nalgebra::Vector3;
use rayon::prelude::*;
use sins_core::batch::{BatchOut, ExactBatch, LinearBatch, SimdPath, SuperposedBatch};
use sins_core::model::{angle_errors, small_rotation};
use sins_core::run::SENSOR_PARAMETERS;
use sins_core::{ErrorHistory, Problem, SinsError, TriadErrors};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// What every row shares: the scenario's problem (its own sensor errors replaced row by row), the
/// method, and the output layout.
pub(super) struct Job {
    base: Problem,
    pub(super) method: Method,
    pub(super) final_only: bool,
    /// The SIMD path of the engine (the widest this processor has).
    pub(super) path: SimdPath,
    /// Numbers per row in each output: 3 T, or 3 with `final_only`.
    pub(super) row_len: usize,
}

/// The nominal problem of a batch: `problem` without sensor or initial errors, with `final_only`
/// its end alone.
pub(super) fn nominal_problem(mut problem: Problem, final_only: bool) -> Problem {
    problem.accelerometer = TriadErrors::ZERO;
    problem.gyro = TriadErrors::ZERO;
    problem.initial_errors = sins_core::InitialErrors::default();
    if final_only {
        problem.output_every = usize::MAX;
    }
    problem
}

/// The batch engine a call uses (`sins_core::batch`): the rows in SIMD lanes along a nominal
/// computed once. Linear full histories and exact errors equal one run per row bit for bit; linear
/// final values are superposed from the sensitivities (to rounding: at most 4e-13 of the row's
/// final values in the tests), 252 products per row instead of an integration.
pub(super) enum Engine {
    Linear(LinearBatch),
    Superposed(SuperposedBatch),
    Exact(ExactBatch),
}

impl Engine {
    /// The engine for `job`, or `None` where the scalar path must run every row (a table beyond
    /// the engine's size, or a nominal it refuses: the scalar path then says why per row).
    pub(super) fn new(job: &Job) -> Option<Self> {
        let engine = match (job.method, job.final_only) {
            (Method::Linear, true) => Self::Superposed(SuperposedBatch::new(&job.base).ok()?),
            (Method::Linear, false) => Self::Linear(LinearBatch::new(&job.base, false).ok()?),
            (Method::Nonlinear, final_only) => Self::Exact(ExactBatch::new(&job.base, final_only).ok()?),
        };
        (3 * engine.times() == job.row_len).then_some(engine)
    }

    fn times(&self) -> usize {
        match self {
            Self::Linear(b) => b.times(),
            Self::Superposed(b) => b.times(),
            Self::Exact(b) => b.times(),
        }
    }

    pub(super) fn name(&self, path: SimdPath) -> String {
        let kind = if matches!(self, Self::Superposed(_)) { "sensitivities" } else { "lanes" };
        format!("{kind}/{}", path.name())
    }

    fn run(
        &self,
        path: SimdPath,
        params: &[f64],
        out: BatchOut<'_>,
        computed: &mut [bool],
        cancel: Option<&AtomicBool>,
    ) -> sins_core::Result<()> {
        match self {
            Self::Linear(b) => b.run(path, params, out, computed, cancel),
            Self::Superposed(b) => b.run(path, params, out, computed),
            Self::Exact(b) => b.run(path, params, out, computed, cancel),
        }
    }
}

/// One row's slices of the four error outputs.
struct RowOut<'a> {
    dr: &'a mut [f64],
    dv: &'a mut [f64],
    dangles: &'a mut [f64],
    phi: &'a mut [f64],
}

impl RowOut<'_> {
    fn fill(&mut self, value: f64) {
        for out in [&mut *self.dr, &mut *self.dv, &mut *self.dangles, &mut *self.phi] {
            out.fill(value);
        }
    }
}

fn write(out: &mut [f64], series: &[Vector3<f64>]) {
    for (o, v) in out.chunks_exact_mut(3).zip(series) {
        o.copy_from_slice(v.as_slice());
    }
}

/// The last output row of a history: `[dR, dV, dangles, phi]`.
fn last_errors(h: &ErrorHistory) -> [Vector3<f64>; 4] {
    let i = h.len() - 1;
    [h.dr_m[i], h.dv_m_s[i], h.dangles_rad[i], h.phi_rad[i]]
}

impl Job {
    /// The job of a batch with `times` output times per row, from `base`, the scenario's problem
    /// without sensor errors, made to watch `cancel` (every row's problem clones it); and the
    /// nominal problem, run once for all the rows.
    pub(super) fn new(
        mut base: Problem,
        cancel: &Arc<AtomicBool>,
        method: Method,
        final_only: bool,
        times: usize,
    ) -> (Self, Problem) {
        base.cancel = Some(Arc::clone(cancel));
        // The nominal flight, the same for every row, from one run without sensor errors.
        let nominal = nominal_problem(base.clone(), final_only);
        (Self { base, method, final_only, path: SimdPath::detected(), row_len: 3 * times }, nominal)
    }

    /// Runs one parameter row and writes its errors.
    fn run_row(&self, params: &[f64; SENSOR_PARAMETERS], out: &mut RowOut<'_>) -> sins_core::Result<()> {
        let mut problem = self.base.with_sensor_parameters(params)?;
        if self.final_only {
            let [dr, dv, dangles, phi] = match self.method {
                Method::Linear => {
                    let (n, e) = problem.final_linear_state()?;
                    let extraction = problem.attitude_extraction;
                    [e.dr_m, e.dv_m_s, angle_errors(&n.a, &e.da, extraction), small_rotation(&n.a, &e.da)]
                }
                Method::Nonlinear => {
                    problem.output_every = usize::MAX;
                    last_errors(&problem.run_nonlinear()?)
                }
            };
            out.dr.copy_from_slice(dr.as_slice());
            out.dv.copy_from_slice(dv.as_slice());
            out.dangles.copy_from_slice(dangles.as_slice());
            out.phi.copy_from_slice(phi.as_slice());
        } else {
            let h = self.method.run(&problem)?;
            if 3 * h.len() != self.row_len {
                return Err(SinsError::Invalid {
                    field: "output".into(),
                    reason: format!("a run gave {} times, the batch expects {}", h.len(), self.row_len / 3),
                });
            }
            write(out.dr, &h.dr_m);
            write(out.dv, &h.dv_m_s);
            write(out.dangles, &h.dangles_rad);
            write(out.phi, &h.phi_rad);
        }
        Ok(())
    }

    /// Runs rows `first..` (as many as `ok` holds) in parallel, skipping rows already marked
    /// failed; returns the rows that failed, in order. With an engine, the rows run in its lanes
    /// and only those it leaves (a check failed, or a bad row) run one by one, which names the
    /// failure as a single run does.
    pub(super) fn run_rows(
        &self,
        engine: Option<&Engine>,
        params: &[f64],
        first: usize,
        outs: [&mut [f64]; 4],
        ok: &mut [bool],
    ) -> Vec<(usize, String)> {
        let Some(engine) = engine else { return self.run_rows_one_by_one(params, first, outs, ok) };
        let [dr, dv, dangles, phi] = outs;
        let mut computed = vec![false; ok.len()];
        let cancel = self.base.cancel.as_deref();
        let out = BatchOut { dr: &mut *dr, dv: &mut *dv, dangles: &mut *dangles, phi: &mut *phi };
        if let Err(failure) = guarded(|| engine.run(self.path, params, out, &mut computed, cancel)) {
            // Cancelled (Ctrl-C), or a failure of the whole block: every row of it reports it,
            // NaN like any failed row.
            let message = failure.to_string();
            for out in [dr, dv, dangles, phi] {
                out.fill(f64::NAN);
            }
            return ok
                .iter_mut()
                .enumerate()
                .filter(|(_, ok)| **ok)
                .map(|(i, ok)| {
                    *ok = false;
                    (first + i, message.clone())
                })
                .collect();
        }
        let w = self.row_len;
        let mut failed = Vec::new();
        for (i, row) in params.chunks_exact(SENSOR_PARAMETERS).enumerate() {
            if ok[i] && !computed[i] {
                let span = i * w..(i + 1) * w;
                let mut out = RowOut {
                    dr: &mut dr[span.clone()],
                    dv: &mut dv[span.clone()],
                    dangles: &mut dangles[span.clone()],
                    phi: &mut phi[span],
                };
                failed.extend(self.run_one(first + i, row, &mut out, &mut ok[i]));
            }
        }
        failed
    }

    /// One row on the scalar path: its errors into `out`, or `(row, message)` with `ok` false and
    /// the row NaN.
    fn run_one(&self, index: usize, row: &[f64], out: &mut RowOut<'_>, ok: &mut bool) -> Option<(usize, String)> {
        let result = guarded(|| {
            let row: &[f64; SENSOR_PARAMETERS] = row
                .try_into()
                .map_err(|_| SinsError::Invalid { field: "params".into(), reason: "row of the wrong length".into() })?;
            self.run_row(row, out)
        });
        result.err().map(|failure| {
            *ok = false;
            out.fill(f64::NAN);
            (index, in_parameter_names(&failure.to_string()))
        })
    }

    /// [`Self::run_rows`] without an engine: every row a single run, in parallel.
    fn run_rows_one_by_one(
        &self,
        params: &[f64],
        first: usize,
        outs: [&mut [f64]; 4],
        ok: &mut [bool],
    ) -> Vec<(usize, String)> {
        let w = self.row_len;
        let [dr, dv, dangles, phi] = outs;
        (
            dr.par_chunks_mut(w),
            dv.par_chunks_mut(w),
            dangles.par_chunks_mut(w),
            phi.par_chunks_mut(w),
            ok.par_iter_mut(),
        )
            .into_par_iter()
            .zip(params.par_chunks_exact(SENSOR_PARAMETERS))
            .enumerate()
            .filter_map(|(i, ((dr, dv, dangles, phi, ok), row))| {
                if !*ok {
                    return None;
                }
                self.run_one(first + i, row, &mut RowOut { dr, dv, dangles, phi }, ok)
            })
            .collect()
    }
}

/// A row's error in the words of its columns: the core names a row's sensor errors as a
/// scenario's keys (`accelerometer.scale[2]`, `gyro.nonorthogonality[0]`, from
/// `TriadErrors::validate`), the params array by `PARAMETER_NAMES` (`accelerometer.scale.z`) and
/// column index, as `check_row` does.
fn in_parameter_names(message: &str) -> String {
    let mut out = message.to_owned();
    for (c, name) in parameter_names().iter().enumerate() {
        let (triad, j) = (if c < 12 { "accelerometer" } else { "gyro" }, c % 12);
        let (quantity, i) = match j {
            0..3 => ("bias", j),
            3..6 => ("scale", j - 3),
            _ => ("nonorthogonality", j - 6),
        };
        for key in [format!("{triad}.{quantity}[{i}]"), format!("{triad}[{j}]")] {
            out = out.replace(&key, &format!("{name} (column {c})"));
        }
    }
    out
}
