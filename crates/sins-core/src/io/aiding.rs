//! `[[aiding]]` and `[filter]` as written in a scenario, and their conversion to SI
//! ([`crate::analysis::Aided`]); the checks name the key and the `[[aiding]]` index.
use crate::analysis::{Aiding, AidingKind, AIDING_KINDS};
use crate::error::{Result, SinsError};
use serde::{Deserialize, Serialize};

/// A sigma: one number for every row, or one per row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SigmaSpec {
    /// The same on every row.
    One(f64),
    /// One per row (three; one for an altitude).
    Rows(Vec<f64>),
}

/// One `[[aiding]]`: a source of fixes (docs/guide/aided.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AidingSpec {
    /// `"position"`, `"velocity"`, `"altitude"`, `"attitude"` or `"zero_velocity"`.
    pub kind: String,
    /// The interval of the fixes, s (each on the step grid).
    pub every_s: f64,
    /// The fixes are at `start_s + k every_s`, `k >= 1` (default: the flight's start; for zero
    /// velocity, the hold segments).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_s: Option<f64>,
    /// No fix after it (default: the flight's end), s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_s: Option<f64>,
    /// Position (m: inertial x, y, z, or north, east, up with a site) or altitude (m) 1-sigma.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<SigmaSpec>,
    /// Velocity or zero-velocity 1-sigma, m/s (north, east, up with a site).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m_s: Option<SigmaSpec>,
    /// Attitude 1-sigma of the three small rotations in body axes, arcsec.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_arcsec: Option<SigmaSpec>,
    /// The aiding sensor (antenna) from the IMU, body axes, m (default zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lever_arm_m: Option<[f64; 3]>,
    /// `[a, b]` pairs, s: a fix at `a <= t < b` is dropped.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outages_s: Vec<[f64; 2]>,
}

/// `[filter]`: the states of the aided filter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterSpec {
    /// The states it estimates (default: position, velocity, attitude, the biases with a spread
    /// and the noise's bias states).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate: Option<Vec<String>>,
    /// Schmidt consider states: in the filter's covariance, never corrected.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub consider: Vec<String>,
    /// False: the filter takes every aiding sensor at the IMU (a mismodelled lever arm).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub model_lever_arm: bool,
}

fn yes() -> bool {
    true
}

#[allow(clippy::trivially_copy_pass_by_ref)]
fn is_true(b: &bool) -> bool {
    *b
}

const ARCSEC_RAD: f64 = std::f64::consts::PI / 180.0 / 3600.0;

impl AidingSpec {
    /// This aiding in SI, `i` its index (which the errors name).
    pub(crate) fn to_aiding(&self, i: usize) -> Result<Aiding> {
        let field = |k: &str| format!("aiding[{i}].{k}");
        let kind = AidingKind::from_name(&self.kind).ok_or_else(|| SinsError::Invalid {
            field: field("kind"),
            reason: format!("unknown kind '{}': one of {}", self.kind, AIDING_KINDS.join(", ")),
        })?;
        let given = [("sigma_m", &self.sigma_m), ("sigma_m_s", &self.sigma_m_s), ("sigma_arcsec", &self.sigma_arcsec)];
        let wanted = kind.sigma_key();
        if let Some((other, _)) = given.iter().find(|(k, v)| *k != wanted && v.is_some()) {
            return Err(SinsError::Invalid {
                field: field(other),
                reason: format!("{} fixes take {wanted}, not {other}", kind.name()),
            });
        }
        let sigma = given.iter().find(|(k, _)| *k == wanted).and_then(|(_, v)| v.as_ref()).ok_or_else(|| {
            SinsError::Invalid { field: field(wanted), reason: format!("{} fixes need their 1-sigma", kind.name()) }
        })?;
        let rows = kind.dimension();
        let mut sigma_si = match sigma {
            SigmaSpec::One(s) => vec![*s; rows],
            SigmaSpec::Rows(v) if v.len() == rows => v.clone(),
            SigmaSpec::Rows(v) => {
                return Err(SinsError::LengthMismatch { field: field(wanted), expected: rows, found: v.len() })
            }
        };
        if kind == AidingKind::Attitude {
            for s in &mut sigma_si {
                *s *= ARCSEC_RAD;
            }
        }
        let aiding = Aiding {
            kind,
            every_s: self.every_s,
            start_s: self.start_s,
            end_s: self.end_s,
            sigma_si,
            lever_arm_m: self.lever_arm_m.unwrap_or_default().into(),
            outages_s: self.outages_s.clone(),
        };
        // The SI sigma of an attitude is checked in arcsec's place: its key names it.
        aiding.validate(i)?;
        Ok(aiding)
    }
}
