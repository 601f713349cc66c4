//! The article's equations, in SI units and radians: the direction cosine matrix (2)
//! ([`dcm_from_angles`]), the sensor errors of section 3 ([`TriadErrors`]), gravity and its gradient
//! ([`Gravity`]), the navigation equations (7) ([`NavState`], [`BodyInputs`]), the error model (8)
//! ([`ErrorState`]), the attitude errors (9) ([`angle_errors`]), the RK4 step they share
//! ([`rk4_step`]), and the sensors' random processes (docs/METHOD.md section 8: [`NoiseModel`], and
//! [`BiasStep`], a correlated bias over one step, exactly). Nothing here knows of flights, files or
//! analyses.
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::model::{angles_from_dcm, dcm_from_angles};
//! use sins_core::units::DEG;
//!
//! // Eq. (2) and its inverse: yaw, pitch, roll back from the DCM (atan2, docs/METHOD.md section 1).
//! let angles = Vector3::new(10.0, 60.0, -20.0) * DEG;
//! let a = dcm_from_angles(&angles);
//! assert!((a.transpose() * a - nalgebra::Matrix3::identity()).amax() < 1e-15);
//! assert!((angles_from_dcm(&a) - angles).amax() < 1e-14);
//! ```
mod angle_errors;
mod attitude;
mod bias_step;
mod earth;
mod error_model;
mod gravity;
mod navigation;
mod noise;
mod rk4;
mod sensor;

pub use angle_errors::*;
pub use attitude::*;
pub use bias_step::*;
pub use earth::*;
pub use error_model::*;
pub use gravity::*;
pub use navigation::*;
pub use noise::*;
pub use rk4::*;
pub use sensor::*;
