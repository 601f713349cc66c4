//! What aids the SINS, in SI: the fixes of each `[[aiding]]` and the filter's model (`[filter]`),
//! their checks, and the fix times on the run's step grid (docs/METHOD.md section 10).
use crate::error::{short, Result, SinsError};
use crate::run::Grid;
use nalgebra::Vector3;

/// What a fix measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AidingKind {
    /// The position of the aiding sensor (a GNSS antenna): inertial axes, or north/east/up with a site.
    Position,
    /// Its velocity relative to the Earth (inertial velocity without a site).
    Velocity,
    /// Its height above the ellipsoid (with a site), else its distance from the Earth's centre.
    Altitude,
    /// The attitude as three small rotations in body axes (a star tracker).
    Attitude,
    /// Zero velocity relative to the Earth, during hold segments (or `start_s`..`end_s`).
    ZeroVelocity,
}

/// The kinds' names, as the scenario writes them.
pub const AIDING_KINDS: [&str; 5] = ["position", "velocity", "altitude", "attitude", "zero_velocity"];

impl AidingKind {
    /// The kind named `name` (one of [`AIDING_KINDS`]).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "position" => Self::Position,
            "velocity" => Self::Velocity,
            "altitude" => Self::Altitude,
            "attitude" => Self::Attitude,
            "zero_velocity" => Self::ZeroVelocity,
            _ => return None,
        })
    }

    /// Its name in the scenario and in the budget's source names.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Position => "position",
            Self::Velocity => "velocity",
            Self::Altitude => "altitude",
            Self::Attitude => "attitude",
            Self::ZeroVelocity => "zero_velocity",
        }
    }

    /// Rows of one fix.
    #[must_use]
    pub fn dimension(self) -> usize {
        if self == Self::Altitude {
            1
        } else {
            3
        }
    }

    /// The key of its sigma and the unit of that key.
    #[must_use]
    pub fn sigma_key(self) -> &'static str {
        match self {
            Self::Position | Self::Altitude => "sigma_m",
            Self::Velocity | Self::ZeroVelocity => "sigma_m_s",
            Self::Attitude => "sigma_arcsec",
        }
    }
}

/// One `[[aiding]]`, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Aiding {
    /// What it measures.
    pub kind: AidingKind,
    /// The interval of its fixes, s.
    pub every_s: f64,
    /// Its first fix is at `start_s + every_s` (`None`: the flight's start; for zero velocity: the
    /// hold segments).
    pub start_s: Option<f64>,
    /// No fix after this time (`None`: the flight's end).
    pub end_s: Option<f64>,
    /// 1-sigma of each row of a fix: m, m/s or rad (one row for altitude). With a site, a
    /// position's or velocity's rows are north, east, up.
    pub sigma_si: Vec<f64>,
    /// The aiding sensor from the IMU, body axes, m.
    pub lever_arm_m: Vector3<f64>,
    /// `[a, b)`: a fix at `a <= t < b` is dropped, s.
    pub outages_s: Vec<[f64; 2]>,
}

/// `[filter]`: the states the filter carries.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FilterModel {
    /// The states it estimates (`None`: the default, [`default_estimate`](crate::analysis::StateLayout)).
    pub estimate: Option<Vec<String>>,
    /// Schmidt consider states: in its covariance, never corrected.
    pub consider: Vec<String>,
    /// False: the filter takes every aiding sensor at the IMU (a mismodelled lever arm, for studies).
    pub model_lever_arm: bool,
}

impl Default for FilterModel {
    fn default() -> Self {
        Self { estimate: None, consider: Vec::new(), model_lever_arm: true }
    }
}

/// Everything about the aiding of one scenario.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Aided {
    /// The `[[aiding]]` entries, in order.
    pub aidings: Vec<Aiding>,
    /// The filter.
    pub filter: FilterModel,
    /// The hold segments of the flight (the vehicle at rest on the pad), `[start, end]`, s.
    pub holds_s: Vec<[f64; 2]>,
}

/// A fix on the step grid: after grid step `step` (1-based: the time `grid.time_s(step - 1) + h`),
/// of aiding `aiding`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixTime {
    /// Its time, exactly the end of its RK4 step as the run computes it, s.
    pub t_s: f64,
    /// The grid step it ends (1..=steps).
    pub step: usize,
    /// The index of its `[[aiding]]`.
    pub aiding: usize,
}

fn key(i: usize, key: &str) -> String {
    format!("aiding[{i}].{key}")
}

fn positive(i: usize, name: &str, v: f64) -> Result<()> {
    if !v.is_finite() {
        return Err(SinsError::NonFinite { field: key(i, name), value: v });
    }
    if v <= 0.0 {
        return Err(SinsError::OutOfRange { field: key(i, name), value: v, reason: "must be > 0".into() });
    }
    Ok(())
}

fn finite(i: usize, name: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SinsError::NonFinite { field: key(i, name), value: v })
    }
}

impl Aiding {
    /// Refuses a sigma `<= 0` or not finite, an interval `<= 0`, an outage with `b <= a`, a lever
    /// arm not finite, a window that ends before it starts; `i` names it.
    pub fn validate(&self, i: usize) -> Result<()> {
        positive(i, "every_s", self.every_s)?;
        if self.sigma_si.len() != self.kind.dimension() {
            return Err(SinsError::LengthMismatch {
                field: key(i, self.kind.sigma_key()),
                expected: self.kind.dimension(),
                found: self.sigma_si.len(),
            });
        }
        for (k, s) in self.sigma_si.iter().enumerate() {
            positive(i, &format!("{}[{k}]", self.kind.sigma_key()), *s)?;
        }
        for (k, l) in self.lever_arm_m.iter().enumerate() {
            finite(i, &format!("lever_arm_m[{k}]"), *l)?;
        }
        if let Some(s) = self.start_s {
            finite(i, "start_s", s)?;
        }
        if let Some(e) = self.end_s {
            finite(i, "end_s", e)?;
            if let Some(s) = self.start_s.filter(|s| e <= *s) {
                return Err(SinsError::OutOfRange {
                    field: key(i, "end_s"),
                    value: e,
                    reason: format!("must be after start_s = {} s", short(s)),
                });
            }
        }
        for (k, [a, b]) in self.outages_s.iter().enumerate() {
            finite(i, &format!("outages_s[{k}][0]"), *a)?;
            finite(i, &format!("outages_s[{k}][1]"), *b)?;
            if b <= a {
                return Err(SinsError::OutOfRange {
                    field: key(i, &format!("outages_s[{k}][1]")),
                    value: *b,
                    reason: format!("an outage [a, b) needs b > a = {} s", short(*a)),
                });
            }
        }
        Ok(())
    }

    fn in_outage(&self, t_s: f64) -> bool {
        self.outages_s.iter().any(|[a, b]| *a <= t_s && t_s < *b)
    }

    /// Its fix times on `grid`, outages dropped: `start + k every_s`, `k >= 1`, up to the end; a
    /// time off the grid is refused naming the key. `holds_s` are the flight's hold segments.
    pub fn fix_times(&self, i: usize, grid: &Grid, holds_s: &[[f64; 2]]) -> Result<Vec<FixTime>> {
        let flight_end_s = grid_end_s(grid);
        let in_holds_only = self.kind == AidingKind::ZeroVelocity && self.start_s.is_none();
        if in_holds_only && holds_s.is_empty() {
            return Err(SinsError::Invalid {
                field: key(i, "start_s"),
                reason: "zero_velocity fixes are taken during hold segments (hold = true), and the flight has none: \
                         give start_s (and end_s) for the time the vehicle is at rest"
                    .into(),
            });
        }
        let start_s = self.start_s.unwrap_or(grid.start_s);
        let end_s = self.end_s.unwrap_or(flight_end_s).min(flight_end_s);
        let tolerance_s = 1e-6 * grid.step_s;
        let mut out = Vec::new();
        for k in 1_u32.. {
            let t = start_s + f64::from(k) * self.every_s;
            if t > end_s + tolerance_s {
                break;
            }
            if t < grid.start_s + 0.5 * grid.step_s {
                continue;
            }
            let step = grid_step_ending_at(grid, t, tolerance_s).ok_or_else(|| SinsError::OutOfRange {
                field: key(i, "every_s"),
                value: self.every_s,
                reason: format!(
                    "the fix at t = {} s is off the step grid (steps of {} s from {} s): fixes must fall on step ends",
                    short(t),
                    short(grid.step_s),
                    short(grid.start_s)
                ),
            })?;
            let t_s = step_end_s(grid, step);
            if self.in_outage(t_s) || (in_holds_only && !holds_s.iter().any(|[a, b]| *a <= t_s && t_s <= *b)) {
                continue;
            }
            out.push(FixTime { t_s, step, aiding: i });
        }
        Ok(out)
    }
}

/// The end of the last step, s.
fn grid_end_s(grid: &Grid) -> f64 {
    step_end_s(grid, grid.steps)
}

/// The end of grid step `step` (1-based), exactly as the run's loop computes it.
#[must_use]
pub fn step_end_s(grid: &Grid, step: usize) -> f64 {
    let h = if step == grid.steps { grid.last_step_s } else { grid.step_s };
    grid.time_s(step - 1) + h
}

fn grid_step_ending_at(grid: &Grid, t_s: f64, tolerance_s: f64) -> Option<usize> {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let k = ((t_s - grid.start_s) / grid.step_s).round().max(1.0) as usize;
    [k, k + 1]
        .into_iter()
        .filter(|&s| s >= 1 && s <= grid.steps)
        .find(|&s| (step_end_s(grid, s) - t_s).abs() <= tolerance_s)
}

impl Aided {
    /// Every fix of every aiding on `grid`, in time order (aidings in their order at one time).
    pub fn fix_times(&self, grid: &Grid) -> Result<Vec<FixTime>> {
        let mut all = Vec::new();
        for (i, a) in self.aidings.iter().enumerate() {
            a.validate(i)?;
            all.extend(a.fix_times(i, grid, &self.holds_s)?);
        }
        all.sort_by(|a, b| a.step.cmp(&b.step).then(a.aiding.cmp(&b.aiding)));
        Ok(all)
    }
}
