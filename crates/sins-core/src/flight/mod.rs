//! The nominal flight: the body-frame inputs as a table, segments or a function ([`Flight`]), a
//! trajectory given as position and attitude samples with the sensor truth derived from smooth curves
//! through them ([`Trajectory`], docs/METHOD.md section 9), the same from a geodetic (aircraft)
//! trajectory ([`GeodeticTrajectory`]), and the Earth it may start from: WGS84, a launch site and its
//! launch-centred frame ([`LaunchFrame`]).
//!
//! ```
//! use sins_core::flight::{Flight, FlightTable};
//!
//! // Samples (t, W, omega) linearly interpolated; a sample time gives that sample exactly.
//! let table = FlightTable::new(&[0.0, 1.0, 2.0], &[[0.0, 9.8, 0.0]; 3], &[[0.0; 3]; 3])?;
//! let flight = Flight::Table(table);
//! assert_eq!((flight.start_s(), flight.end_s()), (0.0, 2.0));
//! # Ok::<(), sins_core::SinsError>(())
//! ```
mod geodetic;
mod launch;
mod table;
mod trajectory;

pub use geodetic::*;
pub use launch::*;
pub use table::*;
pub use trajectory::*;
