//! The nominal flight: the body-frame inputs as a table, segments or a function ([`Flight`]), a
//! trajectory given as position and attitude samples with the sensor truth derived from smooth curves
//! through them ([`Trajectory`], docs/METHOD.md section 9), and the Earth it may start from: WGS84, a
//! launch site and its launch-centred frame ([`LaunchFrame`]).
mod launch;
mod table;
mod trajectory;

pub use launch::*;
pub use table::*;
pub use trajectory::*;
