//! One run: a validated [`Problem`] (flight, sensor errors, initial errors, step and gravity), the
//! step schedule, the linear run of (8) and the exact run (two navigation solutions), the
//! [`ErrorHistory`] they fill, the nominal's [`Closure`] against a trajectory, the errors on the
//! Earth ([`EarthErrors`]) and in the local level of a geodetic flight ([`NedErrors`]), the sensor truth on the step grid ([`SensorTruth`]), and the sensitivities of
//! every error to every parameter ([`Sensitivity`]) with the parameter spaces they are named in.
mod closure;
mod components;
mod earth_errors;
mod exact;
mod history;
mod imu;
mod linear;
mod ned_errors;
mod parameters;
mod problem;
mod schedule;
mod sensitivity;
mod series;
mod validate;

pub use closure::*;
pub use components::*;
pub use earth_errors::*;
pub use history::*;
pub use imu::*;
pub use linear::*;
pub use ned_errors::*;
pub use parameters::*;
pub use problem::*;
pub use schedule::*;
pub use sensitivity::*;
pub(crate) use series::*;
pub use validate::*;
