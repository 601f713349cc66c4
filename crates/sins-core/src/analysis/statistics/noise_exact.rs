//! The exact (nonlinear) error with sensor noise (docs/METHOD.md sections 6 and 8): as
//! [`Problem::run_nonlinear`], but the SINS is driven by `W + dW + n_a(t)`,
//! `omega + d_omega + n_g(t)`, one realisation of the noise of [`crate::model`] drawn by the
//! sampling rule of [`crate::analysis`] (white noise held over the four RK4 stages,
//! biases stepped exactly, each bias the straight line inside a step) from the same stream as that
//! Monte Carlo's sample of the same seed and index. The truth is driven by the true inputs.
use crate::analysis::{sampling_plan, NoiseSampler, NominalSteps, SamplingPlan};
use crate::error::{Result, SinsError};
use crate::model::BodyInputs;
use crate::model::NoiseModel;
use crate::run::ErrorHistory;
use crate::run::Problem;
use nalgebra::Vector3;
use std::cell::RefCell;

/// What the exact error with noise needs once per problem: the sources and every RK4 step's
/// sampling factors (the steps of [`NominalSteps`]).
pub struct NoisePlan {
    sampling: SamplingPlan,
}

impl NoisePlan {
    /// The plan of `noise` on the steps of `problem` (its nominal is integrated once for them).
    pub fn new(problem: &Problem, noise: &NoiseModel) -> Result<Self> {
        noise.validate()?;
        let nominal = NominalSteps::compute(problem)?;
        Ok(Self { sampling: sampling_plan(noise, &nominal) })
    }
}

/// The noise of the current step and where the next input falls in it.
struct Cursor<'a> {
    sampler: NoiseSampler<'a>,
    step: usize,
    time: usize,
    noise: ([Vector3<f64>; 3], [Vector3<f64>; 3]),
}

impl Problem {
    /// The exact error with sample `sample` of `seed`'s noise realisation (`plan` made for this
    /// problem): computed minus true solutions, the computed one driven by the measured inputs
    /// with their errors and the noise. `dangles`, `phi` as in [`Problem::run_nonlinear`].
    pub fn run_nonlinear_with_noise(&self, plan: &NoisePlan, seed: u64, sample: usize) -> Result<ErrorHistory> {
        let sensors = self.sensor_errors();
        let cursor = RefCell::new(Cursor {
            sampler: NoiseSampler::new(&plan.sampling.sources, &plan.sampling.active, seed, sample),
            step: 0,
            time: 0,
            noise: ([Vector3::zeros(); 3], [Vector3::zeros(); 3]),
        });
        // `integrate` prepares each step's three input times in order: start, middle, end.
        let measured = |inputs: &BodyInputs| {
            let mut c = cursor.borrow_mut();
            if c.time == 0 {
                // A plan of another problem: no noise past its steps; refused after the run.
                c.noise = if c.step < plan.sampling.steps() {
                    let f = plan.sampling.factors(c.step);
                    c.sampler.step(f)
                } else {
                    ([Vector3::zeros(); 3], [Vector3::zeros(); 3])
                };
                c.step += 1;
            }
            let (ug, ua) = c.noise;
            let m = c.time;
            c.time = (c.time + 1) % 3;
            BodyInputs {
                accel_m_s2: inputs.accel_m_s2 + sensors.accelerometer.error(&inputs.accel_m_s2) + ua[m],
                rate_rad_s: inputs.rate_rad_s + sensors.gyro.error(&inputs.rate_rad_s) + ug[m],
            }
        };
        let history = self.run_exact(measured)?;
        if cursor.borrow().step != plan.sampling.steps() {
            return Err(SinsError::Invalid {
                field: "noise plan".into(),
                reason: format!(
                    "made for {} RK4 steps, the problem has {}: make it for this problem",
                    plan.sampling.steps(),
                    cursor.borrow().step
                ),
            });
        }
        Ok(history)
    }
}
