//! `sins`: a thin facade over [`sins_core`], the SINS error model of Ardashov et al. (2018).
//!
//! Everything lives in `sins-core`; this crate exists so that the workspace's top-level `tests/`
//! and `benches/` are cargo targets.
pub use sins_core::*;
