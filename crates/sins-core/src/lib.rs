//! # sins-core
//!
//! Errors of a strapdown inertial navigation system (SINS) in an inertial frame, after
//! A. A. Ardashov, V. N. Arseniev, D. S. Silantyev, S. B. Silantyev, "Estimation of accuracy of
//! definition of parameters of movement of the aircraft with a strapdown inertial navigation system
//! in the inertial basis", Mekhatronika, Avtomatizatsiya, Upravlenie 19(3), 2018, pp. 209-216,
//! DOI 10.17587/mau.19.209-216.
//!
//! # The pipeline, and the layer of each step
//! The folders are layers: each uses only the ones above it in this list, never one below.
//! 1. [`model`]: the article's equations, SI only: the DCM (2), the sensor errors (section 3),
//!    gravity and its gradient (point mass or J2), the navigation equations (7), the error model (8)
//!    with its AVX2 step, the attitude errors (9), the RK4 step, the sensors' random processes.
//! 2. [`flight`]: the nominal flight (a table, segments, a trajectory of samples) and the Earth it
//!    may start from (WGS84, a launch site and its frame).
//! 3. [`run`]: a validated [`Problem`], the linear run of (8) and the exact run, the
//!    [`ErrorHistory`] they fill, the closure, the Earth-fixed errors, the sensor truth, and the
//!    sensitivities with the parameter spaces.
//! 4. [`batch`]: many runs at once, the shared nominal computed once and the runs in SIMD lanes.
//! 5. [`analysis`]: the error budget, statistics (covariance, Monte Carlo, sensor noise), the
//!    variance budget and requirements, each on [`analysis::Inputs`] (with a
//!    [`analysis::MonteCarloPlan`] for the statistics).
//! 6. [`io`]: the scenario file ([`Scenario`]), the inputs built from it, the CSV files.
//!
//! [`error`] and [`units`] sit below every layer, [`article`] (the article's example and figures)
//! above them all.
//!
//! ```
//! use sins_core::article::{article_example, compare};
//!
//! // scenario -> problem -> run -> history
//! let problem = article_example().to_problem()?;
//! let history = problem.run_linear()?;
//! // The article's figures, read at their published times, beside the computed errors.
//! let figures = compare(&history).expect("the article's example has the published figures");
//! assert!(!figures.is_empty());
//! // history -> file
//! let mut csv = Vec::new();
//! history.write_csv(&mut csv)?;
//! assert!(csv.starts_with(b"t,dx,dy,dz,"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Conventions: SI units and radians inside; `A` maps body to inertial axes; angle triples are
//! `[psi, theta, gamma]` = yaw (about Y), pitch (about Z), roll (about X); errors are computed minus
//! true.
pub mod analysis;
pub mod article;
pub mod batch;
pub mod error;
pub mod flight;
pub mod io;
pub mod model;
pub mod run;
pub mod units;

pub use analysis::{Inputs, MonteCarloPlan};
pub use error::{Result, SinsError};
pub use flight::{Flight, FlightTable, Segment, Segments};
pub use io::Scenario;
pub use model::{AttitudeExtraction, BodyInputs, Gravity, GravityModel, J2Term, TriadErrors};
pub use run::{
    ArticleParameters, AttitudeError, ErrorHistory, InitialAttitude, InitialErrors, Problem, Sensitivity, CSV_HEADER,
};
