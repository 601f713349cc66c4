//! Arbitrary numbers as a whole run: every field of a `Problem`, with magnitudes from zero through
//! subnormal and huge to NaN and infinity, pitch angles at and near +-90 deg, and durations tied to
//! the step so that most cases take a few to a few thousand steps.
//!
//! The decoded case is what `tests/fuzz_regressions.rs` replays: run a saved input with
//! `SINS_FUZZ_PRINT=1` to print it in the text form of `RunCase::to_text`.
#![no_main]
use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use sins_fuzz::{dcm_rows_from_angles, CaseAttitude, CaseFlight, RunCase};
use std::f64::consts::FRAC_PI_2;

/// One number.
#[derive(Arbitrary, Debug, Clone, Copy)]
enum Num {
    Zero,
    /// +-1.
    Unit(bool),
    /// m * 10^e with |m| <= 1 and e in -4..=4: the ordinary sizes.
    Modest { m: i16, e: u8 },
    /// m * 10^e with e in -330..=330: tiny (subnormal, zero) to huge (and infinite).
    Wide { m: i16, e: i16 },
    /// Any bit pattern: NaN, infinities, subnormals.
    Bits(u64),
}

impl Num {
    fn get(self) -> f64 {
        match self {
            Self::Zero => 0.0,
            Self::Unit(negative) => if negative { -1.0 } else { 1.0 },
            Self::Modest { m, e } => f64::from(m) / 32767.0 * 10f64.powi(i32::from(e % 9) - 4),
            Self::Wide { m, e } => f64::from(m) / 32767.0 * 10f64.powi(i32::from(e) % 331),
            Self::Bits(b) => f64::from_bits(b),
        }
    }
    fn get3(v: [Self; 3]) -> [f64; 3] {
        v.map(Self::get)
    }
}

/// A pitch angle: anything, or at / just off the singularity.
#[derive(Arbitrary, Debug, Clone, Copy)]
enum Pitch {
    Any(Num),
    /// +-(90 deg - offset), offset from 0 (exactly vertical) to tiny and modest.
    NearVertical { negative: bool, offset: Num },
}

#[derive(Arbitrary, Debug, Clone, Copy)]
struct Angles {
    psi: Num,
    theta: Pitch,
    gamma: Num,
}

impl Angles {
    fn get(self) -> [f64; 3] {
        let theta = match self.theta {
            Pitch::Any(n) => n.get(),
            Pitch::NearVertical { negative, offset } => {
                let t = FRAC_PI_2 - offset.get();
                if negative { -t } else { t }
            }
        };
        [self.psi.get(), theta, self.gamma.get()]
    }
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Attitude {
    Angles(Angles),
    /// A proper rotation given as a DCM.
    Dcm(Angles),
    /// A rotation with each entry perturbed by 1e-6 * n (around the acceptance tolerance).
    PerturbedDcm(Angles, [Num; 9]),
    /// Nine arbitrary entries.
    RawDcm([Num; 9]),
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Duration {
    Any(Num),
    /// `n` steps plus a fraction of one.
    Steps { n: u16, fraction: u8 },
    /// The flight's whole span.
    WholeFlight,
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Mu {
    Earth,
    Off,
    Any(Num),
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Center {
    LaunchFrame,
    Geocentric,
    Any([Num; 3]),
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Field {
    PointMass,
    /// J2 about a unit axis (two angles), the valid case.
    J2 { azimuth: Num, elevation: Num },
    /// J2 about any vector (mostly refused: not of unit norm).
    J2Any([Num; 3]),
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Position {
    Any([Num; 3]),
    /// The Earth's centre plus an offset (at it, inside the 1 m guard, just outside it).
    NearCenter([Num; 3]),
}

#[derive(Arbitrary, Debug, Clone, Copy)]
struct Row {
    /// Segment duration, or the time step to the next table sample.
    dt: Num,
    accel: [Num; 3],
    rate: [Num; 3],
}

#[derive(Arbitrary, Debug)]
enum FlightKind {
    Segments(Vec<Row>),
    /// Rows with times `t0 + cumulative dt` (a dt of zero or below is refused by the table).
    Table { t0: Num, rows: Vec<Row> },
}

#[derive(Arbitrary, Debug)]
struct Input {
    step: Num,
    duration: Duration,
    output_every: u8,
    projected: bool,
    mu: Mu,
    center: Center,
    field: Field,
    position: Position,
    velocity: [Num; 3],
    attitude: Attitude,
    d_position: [Num; 3],
    d_velocity: [Num; 3],
    d_attitude_rotation: bool,
    d_attitude: [Num; 3],
    accelerometer: [Num; 12],
    gyro: [Num; 12],
    flight: FlightKind,
}

fn row(r: &Row, first: f64) -> [f64; 7] {
    let (a, w) = (Num::get3(r.accel), Num::get3(r.rate));
    [first, a[0], a[1], a[2], w[0], w[1], w[2]]
}

impl Input {
    fn case(&self) -> RunCase {
        let flight = match &self.flight {
            FlightKind::Segments(rows) => CaseFlight::Segments(rows.iter().take(6).map(|r| row(r, r.dt.get())).collect()),
            FlightKind::Table { t0, rows } => {
                let mut t = t0.get();
                CaseFlight::Table(
                    rows.iter()
                        .take(8)
                        .enumerate()
                        .map(|(i, r)| {
                            if i > 0 {
                                t += r.dt.get();
                            }
                            row(r, t)
                        })
                        .collect(),
                )
            }
        };
        let (start, end) = match &flight {
            CaseFlight::Segments(rows) => (0.0, rows.iter().map(|r| r[0]).sum::<f64>()),
            CaseFlight::Table(rows) => (rows.first().map_or(0.0, |r| r[0]), rows.last().map_or(0.0, |r| r[0])),
        };
        let step_s = self.step.get();
        let duration_s = match self.duration {
            Duration::Any(n) => n.get(),
            Duration::Steps { n, fraction } => step_s * (f64::from(n % 5001) + f64::from(fraction) / 255.0),
            Duration::WholeFlight => end - start,
        };
        let earth_center_m = match self.center {
            Center::LaunchFrame => [0.0, -6_371_000.0, 0.0],
            Center::Geocentric => [0.0; 3],
            Center::Any(c) => Num::get3(c),
        };
        let position_m = match self.position {
            Position::Any(p) => Num::get3(p),
            Position::NearCenter(d) => {
                let d = Num::get3(d);
                [earth_center_m[0] + d[0], earth_center_m[1] + d[1], earth_center_m[2] + d[2]]
            }
        };
        let attitude = match self.attitude {
            Attitude::Angles(a) => CaseAttitude::Angles(a.get()),
            Attitude::Dcm(a) => CaseAttitude::Dcm(dcm_rows_from_angles(a.get())),
            Attitude::PerturbedDcm(a, d) => {
                let mut m = dcm_rows_from_angles(a.get());
                for (x, n) in m.iter_mut().zip(d) {
                    *x += 1e-6 * n.get();
                }
                CaseAttitude::Dcm(m)
            }
            Attitude::RawDcm(m) => CaseAttitude::Dcm(m.map(Num::get)),
        };
        RunCase {
            step_s,
            duration_s,
            output_every: usize::from(self.output_every.max(1)),
            projected: self.projected,
            mu_m3_s2: match self.mu {
                Mu::Earth => 3.986e14,
                Mu::Off => 0.0,
                Mu::Any(n) => n.get(),
            },
            earth_center_m,
            j2_polar_axis: match self.field {
                Field::PointMass => None,
                Field::J2 { azimuth, elevation } => {
                    let (az, el) = (azimuth.get(), elevation.get());
                    Some([el.cos() * az.cos(), el.sin(), el.cos() * az.sin()])
                }
                Field::J2Any(v) => Some(Num::get3(v)),
            },
            position_m,
            velocity_m_s: Num::get3(self.velocity),
            attitude,
            d_position_m: Num::get3(self.d_position),
            d_velocity_m_s: Num::get3(self.d_velocity),
            d_attitude_rotation: self.d_attitude_rotation,
            d_attitude: Num::get3(self.d_attitude),
            accelerometer: self.accelerometer.map(Num::get),
            gyro: self.gyro.map(Num::get),
            flight,
        }
    }
}

fuzz_target!(|input: Input| {
    let case = input.case();
    if std::env::var_os("SINS_FUZZ_PRINT").is_some() {
        eprintln!("{}", case.to_text());
    }
    sins_fuzz::whole_run(&case);
});
