//! Statistics of the errors for uncertain sensors: linear propagation of the covariance through
//! the sensitivities of [`crate::run`], a Monte Carlo of the linear model pushed through the
//! same sensitivities, and an optional Monte Carlo of the exact nonlinear error (docs/METHOD.md
//! section 6) to show where linearity ends. With sensor noise (in [`Inputs`](crate::analysis::Inputs)) the covariance is the total of
//! [`total_covariance`], the linear Monte Carlo that of [`noise_monte_carlo`], and the exact error is driven by the same noise
//! realisations (docs/METHOD.md section 8).
//!
//! # The `[uncertainty]` section of a scenario
//! ```toml
//! [uncertainty]
//! distribution = "normal"          # or "uniform"; required
//! [uncertainty.accelerometer]      # the keys of [accelerometer]
//! bias_m_s2 = [0.01, 0.01, 0.01]
//! scale = [0.01, 0.01, 0.01]
//! nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
//! [uncertainty.gyro]               # the keys of [gyro]
//! bias_deg_h = [1.0, 1.0, 1.0]
//! scale = [0.01, 0.01, 0.01]
//! nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
//! [uncertainty.initial_errors]     # the keys of [initial_errors]
//! position_m = [10.0, 10.0, 10.0]
//! velocity_m_s = [0.1, 0.1, 0.1]
//! attitude_deg = [0.1, 0.1, 0.1]   # or rotation_rad, the key the scenario's initial_errors use
//! ```
//! Each value is the 1-sigma of a normal distribution, or the half-width of a uniform one, of
//! that parameter, in the unit of its key; omitted keys (and sections) are zero; unknown keys are
//! errors. Every parameter is independent of the others.
//!
//! # Mean and spread
//! The samples are drawn in the article's parameters (bias, scale, non-orthogonality per axis,
//! initial errors) **around the scenario's present values**: the mean of each parameter is its
//! value in `[accelerometer]`, `[gyro]`, `[initial_errors]`, its spread the uncertainty. A
//! zero-mean study sets the present values to zero.
//!
//! # Where first order is used
//! - The covariance: `Sigma_p = J Sigma_x J^T` with `J = dp/dx` of the map from the article's
//!   parameters to the linear ones ([`crate::run::ParameterMap::jacobian`], at the mean: the products
//!   `(1 + k_i) phi` of `M = (I + K)(I + N) - I` and the initial attitude `A(angles + d)` are
//!   linearised), then `sigma_c(t)^2 = (R_c S(t)) Sigma_p (R_c S(t))^T`, with `R_c` the
//!   component map of [`component_rows`] (exact for `dR`, `dV`, `phi`; the angle errors (9)
//!   linearised at the mean `A + dA`). `Sigma_x` is diagonal: `sigma^2` (normal) or
//!   `half_width^2 / 3` (uniform).
//! - The Monte Carlo is exact in the map: each sample is mapped to `p` exactly and its angle
//!   errors taken by (9) from `A + dA`. Only the error model (8) itself is linear; the nonlinear
//!   Monte Carlo removes that too.
//!
//! # Reproducibility
//! Samples are drawn in chunks of [`LINEAR_UNIT_SAMPLES`]: chunk `c` uses `ChaCha8` seeded with `seed` on stream
//! `c`, each sample 33 draws in the order of [`ArticleParameters::values`] (all 33, zero spread or
//! not). So sample `i` is the same whatever the number of threads or runs, the nonlinear and the
//! linear Monte Carlo with one seed see the same samples, and sums are reduced in chunk order:
//! a seed gives bit-identical results.
mod assemble;
mod covariance;
mod earth;
mod exact_monte_carlo;
mod monte_carlo;
mod ned;
mod noise_covariance;
mod noise_exact;
mod noise_monte_carlo;
mod noise_sampling;
mod uncertainty;
mod warnings;

pub use assemble::*;
pub use covariance::*;
pub use earth::*;
pub use exact_monte_carlo::*;
pub use monte_carlo::*;
pub use ned::*;
pub use noise_covariance::*;
pub use noise_exact::*;
pub use noise_monte_carlo::*;
pub use noise_sampling::*;
pub use uncertainty::*;
pub use warnings::*;
