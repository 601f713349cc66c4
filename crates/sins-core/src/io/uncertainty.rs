//! The `[uncertainty]` section in SI: the random constants' spreads ([`UncertaintySpec::to_uncertainty`],
//! checked against the bounds of [`crate::analysis::Uncertainty`]) and the noise processes in datasheet
//! units converted once ([`UncertaintySpec::noise_si`], the constants of [`crate::units`]).
use crate::analysis::{Uncertainty, MAX_ATTITUDE_SPREAD_RAD, MAX_POSITION_SPREAD_M, MAX_VELOCITY_SPREAD_M_S};
use crate::error::{Result, SinsError};
use crate::io::{Scenario, UncertaintySpec};
use crate::model::{check_value, correlation_error, NoiseModel, TriadNoise};
use crate::run::{AttitudeParametrization, ARTICLE_PARAMETERS};
use crate::units::{
    ARCMIN, DEG, DEG_PER_H, DEG_PER_H_PER_RT_H, DEG_PER_H_PER_RT_HZ, DEG_PER_RT_H, DEG_PER_S_PER_RT_HZ, MICRO_G,
    MICRO_G_PER_RT_HZ, M_S2_PER_RT_H, M_S_PER_RT_H,
};

impl UncertaintySpec {
    /// Converts to SI, checking that every value is finite, not negative and not absurd: at most
    /// the bounds of a sensor error ([`crate::model::MAX_BIAS_SI`], [`crate::model::MAX_SCALE_ERROR`],
    /// [`crate::model::MAX_NONORTHOGONALITY_RAD`]) and [`MAX_POSITION_SPREAD_M`],
    /// [`MAX_VELOCITY_SPREAD_M_S`], [`MAX_ATTITUDE_SPREAD_RAD`], so that no variance overflows and
    /// the linear model is not pushed to sizes where it means nothing. Errors name the key
    /// (`uncertainty.gyro.scale[2]`) and give the bound in the key's unit.
    pub fn to_uncertainty(&self) -> Result<Uncertainty> {
        use crate::model::{MAX_BIAS_SI, MAX_NONORTHOGONALITY_RAD, MAX_SCALE_ERROR};
        let mut spread_si = [0.0; ARTICLE_PARAMETERS];
        let mut put = |field: &str, offset: usize, values: &[f64], unit: f64, bound_si: f64| -> Result<()> {
            for (i, v) in values.iter().enumerate() {
                if !v.is_finite() || *v < 0.0 || v * unit > bound_si {
                    return Err(SinsError::OutOfRange {
                        field: format!("uncertainty.{field}[{i}]"),
                        value: *v,
                        reason: format!(
                            "a spread must be finite, >= 0 and at most {}",
                            crate::error::short(bound_si / unit)
                        ),
                    });
                }
                spread_si[offset + i] = v * unit;
            }
            Ok(())
        };
        let (a, g, e) = (&self.accelerometer, &self.gyro, &self.initial_errors);
        put("accelerometer.bias_m_s2", 0, &a.bias_m_s2, 1.0, MAX_BIAS_SI)?;
        put("accelerometer.scale", 3, &a.scale, 1.0, MAX_SCALE_ERROR)?;
        put("accelerometer.nonorthogonality_arcmin", 6, &a.nonorthogonality_arcmin, ARCMIN, MAX_NONORTHOGONALITY_RAD)?;
        put("gyro.bias_deg_h", 12, &g.bias_deg_h, DEG_PER_H, MAX_BIAS_SI)?;
        put("gyro.scale", 15, &g.scale, 1.0, MAX_SCALE_ERROR)?;
        put("gyro.nonorthogonality_arcmin", 18, &g.nonorthogonality_arcmin, ARCMIN, MAX_NONORTHOGONALITY_RAD)?;
        put("initial_errors.position_m", 24, &e.position_m, 1.0, MAX_POSITION_SPREAD_M)?;
        put("initial_errors.velocity_m_s", 27, &e.velocity_m_s, 1.0, MAX_VELOCITY_SPREAD_M_S)?;
        let attitude = match (e.attitude_deg, e.rotation_rad) {
            (Some(_), Some(_)) => {
                return Err(SinsError::Invalid {
                    field: "uncertainty.initial_errors.attitude_deg".into(),
                    reason: "give uncertainty.initial_errors.attitude_deg or rotation_rad, not both".into(),
                })
            }
            (Some(d), None) => {
                put("initial_errors.attitude_deg", 30, &d, DEG, MAX_ATTITUDE_SPREAD_RAD)?;
                Some(AttitudeParametrization::Angles)
            }
            (None, Some(r)) => {
                put("initial_errors.rotation_rad", 30, &r, 1.0, MAX_ATTITUDE_SPREAD_RAD)?;
                Some(AttitudeParametrization::Rotation)
            }
            (None, None) => None,
        };
        Ok(Uncertainty { distribution: self.distribution, spread_si, attitude })
    }
}

impl Scenario {
    /// The `[uncertainty]` section in SI, if there is one.
    pub fn uncertainty_si(&self) -> Result<Option<Uncertainty>> {
        self.uncertainty.as_ref().map(UncertaintySpec::to_uncertainty).transpose()
    }
}

/// Converts one key's values: checked finite and >= 0, times `unit`.
fn convert(field: &str, values: Option<[f64; 3]>, unit: f64) -> Result<Option<[f64; 3]>> {
    let Some(values) = values else { return Ok(None) };
    for (i, v) in values.iter().enumerate() {
        check_value(&format!("{field}[{i}]"), *v)?;
    }
    Ok(Some(values.map(|v| v * unit)))
}

/// One of several spellings of a key, each `(key, values, unit)`: an error naming two of them
/// when more than one is given.
fn one_of(section: &str, spellings: &[(&str, Option<[f64; 3]>, f64)]) -> Result<[f64; 3]> {
    let given: Vec<&str> = spellings.iter().filter(|(_, v, _)| v.is_some()).map(|(k, _, _)| *k).collect();
    if let [first, second, ..] = given[..] {
        return Err(SinsError::Invalid {
            field: format!("{section}.{first}"),
            reason: format!("give {section}.{first} or {section}.{second}, not both"),
        });
    }
    for (key, values, unit) in spellings {
        if let Some(si) = convert(&format!("{section}.{key}"), *values, *unit)? {
            return Ok(si);
        }
    }
    Ok([0.0; 3])
}

/// The Gauss-Markov pair: sigma (SI) and correlation times, checked together. A correlation time
/// is required (> 0) only where its sigma is nonzero; elsewhere it may be 0 or absent, as `sins allan`
/// prints it for an axis whose bias the record cannot see.
fn gauss_markov(section: &str, sigma_key: &str, sigma: [f64; 3], correlation: Option<[f64; 3]>) -> Result<[f64; 3]> {
    let key = format!("{section}.bias_correlation_s");
    let Some(t) = correlation else {
        if let Some(i) = sigma.iter().position(|s| *s > 0.0) {
            return Err(SinsError::Invalid {
                field: key,
                reason: format!("{section}.{sigma_key}[{i}] is nonzero: its correlation time is required"),
            });
        }
        return Ok([0.0; 3]);
    };
    for (i, v) in t.iter().enumerate() {
        let field = format!("{key}[{i}]");
        if !v.is_finite() {
            return Err(SinsError::NonFinite { field, value: *v });
        }
        if *v < 0.0 || (*v == 0.0 && sigma[i] > 0.0) {
            return Err(correlation_error(&field, *v));
        }
    }
    Ok(t)
}

impl UncertaintySpec {
    /// The noise processes of `[uncertainty.gyro]` and `[uncertainty.accelerometer]` in SI. Errors
    /// name the key (`uncertainty.gyro.bias_correlation_s[2]`): a negative or non-finite value, a
    /// correlation time <= 0 or missing where its bias instability is nonzero, both spellings of
    /// one key.
    pub fn noise_si(&self) -> Result<NoiseModel> {
        let (g, a) = (&self.gyro, &self.accelerometer);
        let gs = "uncertainty.gyro";
        let gyro_sigma =
            convert(&format!("{gs}.bias_instability_deg_h"), g.bias_instability_deg_h, DEG_PER_H)?.unwrap_or_default();
        let gyro = TriadNoise {
            white: one_of(
                gs,
                &[
                    ("angle_random_walk_deg_rt_h", g.angle_random_walk_deg_rt_h, DEG_PER_RT_H),
                    ("angle_random_walk_deg_h_rt_hz", g.angle_random_walk_deg_h_rt_hz, DEG_PER_H_PER_RT_HZ),
                    ("angle_random_walk_deg_s_rt_hz", g.angle_random_walk_deg_s_rt_hz, DEG_PER_S_PER_RT_HZ),
                ],
            )?,
            bias_sigma: gyro_sigma,
            correlation_s: gauss_markov(gs, "bias_instability_deg_h", gyro_sigma, g.bias_correlation_s)?,
            random_walk: convert(
                &format!("{gs}.rate_random_walk_deg_h_rt_h"),
                g.rate_random_walk_deg_h_rt_h,
                DEG_PER_H_PER_RT_H,
            )?
            .unwrap_or_default(),
        };
        let as_ = "uncertainty.accelerometer";
        let white = one_of(
            as_,
            &[
                ("velocity_random_walk_m_s_rt_h", a.velocity_random_walk_m_s_rt_h, M_S_PER_RT_H),
                ("velocity_random_walk_ug_rt_hz", a.velocity_random_walk_ug_rt_hz, MICRO_G_PER_RT_HZ),
            ],
        )?;
        let accel_sigma = one_of(
            as_,
            &[
                ("bias_instability_m_s2", a.bias_instability_m_s2, 1.0),
                ("bias_instability_ug", a.bias_instability_ug, MICRO_G),
            ],
        )?;
        let sigma_key = if a.bias_instability_ug.is_some() { "bias_instability_ug" } else { "bias_instability_m_s2" };
        let accelerometer = TriadNoise {
            white,
            bias_sigma: accel_sigma,
            correlation_s: gauss_markov(as_, sigma_key, accel_sigma, a.bias_correlation_s)?,
            random_walk: convert(
                &format!("{as_}.acceleration_random_walk_m_s2_rt_h"),
                a.acceleration_random_walk_m_s2_rt_h,
                M_S2_PER_RT_H,
            )?
            .unwrap_or_default(),
        };
        Ok(NoiseModel { gyro, accelerometer })
    }
}

impl Scenario {
    /// The noise processes of the `[uncertainty]` section in SI (zero without one).
    pub fn noise_si(&self) -> Result<NoiseModel> {
        self.uncertainty.as_ref().map_or(Ok(NoiseModel::default()), UncertaintySpec::noise_si)
    }
}
