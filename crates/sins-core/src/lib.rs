//! # sins-core
//!
//! Errors of a strapdown inertial navigation system (SINS) in an inertial frame, after
//! A. A. Ardashov, V. N. Arseniev, D. S. Silantyev, S. B. Silantyev, "Estimation of accuracy of
//! definition of parameters of movement of the aircraft with a strapdown inertial navigation system
//! in the inertial basis", Mekhatronika, Avtomatizatsiya, Upravlenie 19(3), 2018, pp. 209-216,
//! DOI 10.17587/mau.19.209-216.
//!
//! One module per idea of the method:
//! - [`attitude`]: the DCM of eq. (2) and its inverse (atan2, clamped asin);
//! - [`sensor`]: the triad error model (bias, scale, non-orthogonality);
//! - [`gravity`]: point-mass (or point-mass plus J2) gravity and its gradient (sign of docs/METHOD.md section 4);
//! - [`flight`]: the nominal body-frame inputs (table, segments, function);
//! - [`navigation`]: the navigation equations (7);
//! - [`launch`]: a launch site on the rotating Earth (WGS84), its launch-centred frame and the pad;
//!   [`earth_errors`]: the errors in the Earth-fixed frame and on the ground;
//! - [`trajectory`]: a flight given as position and attitude samples, the sensor truth derived
//!   from smooth curves through them (docs/METHOD.md section 9); [`closure`]: how closely the
//!   integrated nominal gives it back; [`imu`]: the sensor truth on the step grid, as a flight CSV;
//! - [`error_model`]: the error model (8);
//! - [`rk4`]: the fixed-step classic Runge-Kutta step they share;
//! - [`angle_errors`]: the attitude errors (9) and the small rotation phi;
//! - [`nonlinear`]: the exact error, two nonlinear runs, for validation;
//! - [`noise`]: the random processes of the sensors (docs/METHOD.md section 8); [`bias_step`]:
//!   a correlated bias over one RK4 step, exactly; [`noise_covariance`]: their covariance along the nominal; [`variance_budget`]: the variance
//!   of every component from every independent source; [`noise_monte_carlo`]: the Monte Carlo
//!   with the noise sampled on the RK4 grid; [`noise_nonlinear`]: the exact error with one
//!   realisation of the noise;
//! - [`batch`]: many runs at once, the shared nominal computed once and the runs in SIMD lanes;
//! - [`problem`]: a validated run and the integration loop; [`scenario`]: the file format;
//!   [`result`]: the time series and their CSV.
//!
//! Conventions: SI units and radians inside; `A` maps body to inertial axes; angle triples are
//! `[psi, theta, gamma]` = yaw (about Y), pitch (about Z), roll (about X); errors are computed minus
//! true.
pub mod angle_errors;
pub mod article;
pub mod attitude;
pub mod batch;
pub mod bias_step;
pub mod budget;
pub mod closure;
pub mod earth_errors;
pub mod error;
pub mod error_model;
pub mod flight;
pub mod gravity;
pub mod imu;
pub mod launch;
pub mod navigation;
pub mod noise;
pub mod noise_covariance;
pub mod noise_monte_carlo;
pub mod noise_nonlinear;
pub mod nonlinear;
pub mod problem;
pub mod requirements;
pub mod result;
pub mod rk4;
pub mod scenario;
pub mod sensitivity;
pub mod sensor;
pub mod statistics;
pub mod trajectory;
pub mod units;
pub mod variance_budget;

pub use angle_errors::AttitudeExtraction;
pub use error::{Result, SinsError};
pub use flight::{BodyInputs, Flight, FlightTable, Segment, Segments};
pub use gravity::{Gravity, GravityModel, J2Term};
pub use problem::{AttitudeError, InitialAttitude, InitialErrors, Problem};
pub use result::{ErrorHistory, CSV_HEADER};
pub use scenario::Scenario;
pub use sensitivity::{ArticleParameters, Sensitivity};
pub use sensor::TriadErrors;
