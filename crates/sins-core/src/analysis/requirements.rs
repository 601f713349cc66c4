//! Requirements on the navigation errors: a verdict per requirement with its margin, and the
//! allocation of the error budget among the sensor error groups, all from the sensitivities of
//! [`crate::run`] (the linear model (8)).
//!
//! # The requirements file (TOML)
//! ```toml
//! [[requirement]]
//! name = "final position"            # optional, for the report
//! quantity = "position_error_norm"   # see below
//! at = "end"                         # "end" (default), "max" (over the whole flight) or seconds
//! limit = 500.0                      # in the quantity's unit: m, m/s, deg
//! basis = "value"                    # "value" (default) or "3sigma" (needs [uncertainty])
//!
//! [[requirement]]
//! quantity = "dtheta"
//! at = "max"
//! limit = 0.5
//! ```
//! `quantity` is a component, `dx`, `dy`, `dz` (m), `dvx`, `dvy`, `dvz` (m/s), `dpsi`, `dtheta`,
//! `dgamma` (deg, eq. (9)), `phi_x`, `phi_y`, `phi_z` (deg, the small rotation), or a norm:
//! `position_error_norm` = |dR| (m), `velocity_error_norm` = |dV| (m/s), `attitude_error_norm` =
//! |phi| (deg). A component is compared by its magnitude. Unknown keys and values are errors.
//!
//! With a launch site (`[launch]`, or a geodetic trajectory's) the errors on the ground too, in m,
//! the names of `summary.json`'s `earth` block without `_m`: `downrange`, `crossrange`, `up` (the
//! Earth-fixed launch axes X, Z, Y), `north`, `east`, `local_up` (at the vehicle), `horizontal`
//! (`sqrt(north^2 + east^2)`; its `3sigma` is the radius about the truth holding 99.73 % of the
//! horizontal Gaussian, exact for an ellipse), and `cep50` (needs `[uncertainty]`; basis `value`
//! only: the CEP50 of the covariance, about the truth). Without a site they are refused.
use crate::error::{in_user_words, short, Result, SinsError};
use crate::units::DEG;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// What a requirement limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Position error along X, m.
    Dx,
    /// Position error along Y, m.
    Dy,
    /// Position error along Z, m.
    Dz,
    /// Velocity error along X, m/s.
    Dvx,
    /// Velocity error along Y, m/s.
    Dvy,
    /// Velocity error along Z, m/s.
    Dvz,
    /// Yaw error of eq. (9), deg.
    Dpsi,
    /// Pitch error of eq. (9), deg.
    Dtheta,
    /// Roll error of eq. (9), deg.
    Dgamma,
    /// Small rotation about X, deg.
    PhiX,
    /// Small rotation about Y, deg.
    PhiY,
    /// Small rotation about Z, deg.
    PhiZ,
    /// |dR|, m.
    PositionErrorNorm,
    /// |dV|, m/s.
    VelocityErrorNorm,
    /// |phi|, deg.
    AttitudeErrorNorm,
    /// Earth-fixed launch-frame X error, m (needs a site).
    Downrange,
    /// Earth-fixed launch-frame Z error, m.
    Crossrange,
    /// Earth-fixed launch-frame Y error (the site's up), m.
    Up,
    /// North error at the vehicle, m.
    North,
    /// East error at the vehicle, m.
    East,
    /// Up error at the vehicle (the height error), m.
    LocalUp,
    /// `sqrt(north^2 + east^2)`, m.
    Horizontal,
    /// The CEP50 of the horizontal error's Gaussian, m (needs `[uncertainty]`).
    Cep50,
}

/// How a quantity is read from the errors.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Measure {
    /// Components of [`crate::run::COMPONENTS`], and whether their norm is taken.
    Components(std::ops::Range<usize>, bool),
    /// One of the nine Earth-fixed errors (index into [`crate::run::EARTH_CSV_HEADER`] after `t`).
    Earth(usize),
    /// The horizontal (north, east) error's length.
    Horizontal,
    /// The horizontal error's CEP50.
    Cep50,
}

impl Quantity {
    /// The components (indices into [`crate::run::COMPONENTS`]) and whether their norm is
    /// taken.
    pub(crate) fn measure(self) -> Measure {
        match self {
            Self::PositionErrorNorm => Measure::Components(0..3, true),
            Self::VelocityErrorNorm => Measure::Components(3..6, true),
            Self::AttitudeErrorNorm => Measure::Components(9..12, true),
            // The Earth-fixed columns dx, dy, dz: X downrange, Y up, Z crossrange.
            Self::Downrange => Measure::Earth(0),
            Self::Up => Measure::Earth(1),
            Self::Crossrange => Measure::Earth(2),
            Self::North => Measure::Earth(6),
            Self::East => Measure::Earth(7),
            Self::LocalUp => Measure::Earth(8),
            Self::Horizontal => Measure::Horizontal,
            Self::Cep50 => Measure::Cep50,
            other => {
                let i = other as usize;
                Measure::Components(i..i + 1, false)
            }
        }
    }

    /// True for the errors on the ground, which need a launch site.
    #[must_use]
    pub fn on_the_ground(self) -> bool {
        !matches!(self.measure(), Measure::Components(..))
    }

    /// The unit of its limit: `m`, `m/s` or `deg`.
    #[must_use]
    pub fn unit(self) -> &'static str {
        match self.measure() {
            Measure::Components(range, _) => match range.start {
                0..3 => "m",
                3..6 => "m/s",
                _ => "deg",
            },
            _ => "m",
        }
    }

    pub(crate) fn si_per_unit(self) -> f64 {
        if self.unit() == "deg" {
            DEG
        } else {
            1.0
        }
    }

    /// Its name in the file.
    #[must_use]
    pub fn name(self) -> &'static str {
        const NAMES: [&str; 23] = [
            "dx",
            "dy",
            "dz",
            "dvx",
            "dvy",
            "dvz",
            "dpsi",
            "dtheta",
            "dgamma",
            "phi_x",
            "phi_y",
            "phi_z",
            "position_error_norm",
            "velocity_error_norm",
            "attitude_error_norm",
            "downrange",
            "crossrange",
            "up",
            "north",
            "east",
            "local_up",
            "horizontal",
            "cep50",
        ];
        NAMES[self as usize]
    }
}

/// When a requirement applies: in the file `"end"`, `"max"` or a number of seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum At {
    /// At the last output time.
    #[default]
    End,
    /// The largest value over every output time.
    Max,
    /// At the output time nearest to this flight time, s (it must lie within the run; the result's
    /// `t_s` is the output time used).
    Time(f64),
}

impl fmt::Display for At {
    /// `end`, `max` or `at 30.0 s`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::End => f.write_str("end"),
            Self::Max => f.write_str("max"),
            Self::Time(t) => write!(f, "at {} s", short(*t)),
        }
    }
}

impl Serialize for At {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Self::End => serializer.serialize_str("end"),
            Self::Max => serializer.serialize_str("max"),
            Self::Time(t) => serializer.serialize_f64(*t),
        }
    }
}

impl<'de> Deserialize<'de> for At {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = At;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("\"end\", \"max\" or a time in seconds")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<At, E> {
                match v {
                    "end" => Ok(At::End),
                    "max" => Ok(At::Max),
                    other => Err(E::custom(format!("expected \"end\", \"max\" or a time in seconds, found {other:?}"))),
                }
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<At, E> {
                Ok(At::Time(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<At, E> {
                #[allow(clippy::cast_precision_loss)]
                Ok(At::Time(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<At, E> {
                #[allow(clippy::cast_precision_loss)]
                Ok(At::Time(v as f64))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// What is compared with the limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Basis {
    /// The linear model with the present errors.
    #[default]
    #[serde(rename = "value")]
    Value,
    /// `|mean| + 3 sigma` (needs `[uncertainty]`).
    #[serde(rename = "3sigma")]
    ThreeSigma,
}

/// One `[[requirement]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Requirement {
    /// A name for the report (default: quantity, time and basis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// What is limited.
    pub quantity: Quantity,
    /// When (default `end`).
    #[serde(default)]
    pub at: At,
    /// The limit, in the quantity's unit (m, m/s, deg); > 0.
    pub limit: f64,
    /// Value or 3 sigma (default `value`).
    #[serde(default)]
    pub basis: Basis,
}

impl Requirement {
    /// The name given, or `quantity at basis`.
    #[must_use]
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| {
            let at = self.at;
            let basis = if self.basis == Basis::Value { "value" } else { "3sigma" };
            format!("{} {at} {basis}", self.quantity.name())
        })
    }
}

/// A requirements file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Requirements {
    /// The `[[requirement]]` entries, at least one.
    #[serde(default)]
    pub requirement: Vec<Requirement>,
}

impl Requirements {
    /// Parses and checks TOML text: parse errors as [`SinsError::Parse`], a bad value as
    /// [`SinsError::Invalid`] naming `requirement[i].field`.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let r: Self = toml::from_str(text).map_err(|e| SinsError::Parse { message: in_user_words(&e.to_string()) })?;
        r.validate()?;
        Ok(r)
    }

    /// Reads a requirements file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| SinsError::Io { path: path.display().to_string(), reason: e.to_string() })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            SinsError::Parse { message } => SinsError::Parse { message: format!("{}: {message}", path.display()) },
            other => other,
        })
    }

    /// Checks that there is at least one requirement and that every limit is finite and > 0.
    pub fn validate(&self) -> Result<()> {
        if self.requirement.is_empty() {
            return Err(SinsError::Invalid { field: "requirement".into(), reason: "no [[requirement]] given".into() });
        }
        for (i, r) in self.requirement.iter().enumerate() {
            if !r.limit.is_finite() || r.limit <= 0.0 {
                return Err(SinsError::Invalid {
                    field: format!("requirement[{i}].limit"),
                    reason: format!("must be a finite number > 0, found {}", short(r.limit)),
                });
            }
            if r.quantity == Quantity::Cep50 && r.basis != Basis::Value {
                return Err(SinsError::Invalid {
                    field: format!("requirement[{i}].basis"),
                    reason: "cep50 is a statistic already (50 % of the horizontal Gaussian): its basis is \"value\""
                        .into(),
                });
            }
            if let At::Time(t) = r.at {
                if !t.is_finite() {
                    return Err(SinsError::Invalid {
                        field: format!("requirement[{i}].at"),
                        reason: format!("a time must be a finite number of seconds, found {}", short(t)),
                    });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_files_keys_parse_and_bad_ones_are_refused() {
        let r = Requirements::from_toml_str(
            "[[requirement]]\nquantity = \"position_error_norm\"\nat = \"end\"\nlimit = 500.0\nbasis = \"value\"\n\
             [[requirement]]\nquantity = \"dtheta\"\nat = \"max\"\nlimit = 0.5\nbasis = \"3sigma\"\n\
             [[requirement]]\nquantity = \"phi_x\"\nlimit = 1.0\n",
        )
        .unwrap();
        assert_eq!(r.requirement[0].quantity, Quantity::PositionErrorNorm);
        assert_eq!(r.requirement[1].basis, Basis::ThreeSigma);
        assert_eq!((r.requirement[2].quantity, r.requirement[2].at), (Quantity::PhiX, At::End));
        assert_eq!(Quantity::PhiX.name(), "phi_x");
        assert_eq!(Quantity::Dvz.unit(), "m/s");
        assert_eq!(Quantity::AttitudeErrorNorm.unit(), "deg");
        for bad in [
            "[[requirement]]\nquantity = \"dq\"\nlimit = 1.0\n",
            "[[requirement]]\nquantity = \"dx\"\nlimit = 1.0\nbasis = \"2sigma\"\n",
            "[[requirement]]\nquantity = \"dx\"\nlimit = 1.0\nlimt = 2.0\n",
            "[[requirement]]\nquantity = \"dx\"\n",
        ] {
            assert!(matches!(Requirements::from_toml_str(bad), Err(SinsError::Parse { .. })), "{bad}");
        }
        match Requirements::from_toml_str("[[requirement]]\nquantity = \"dx\"\nlimit = -1.0\n") {
            Err(SinsError::Invalid { field, .. }) => assert_eq!(field, "requirement[0].limit"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(Requirements::from_toml_str(""), Err(SinsError::Invalid { .. })));
    }
}
