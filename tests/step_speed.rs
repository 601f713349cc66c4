//! The fast joint RK4 step (`error_model::joint_rk4_step`, AVX2 where the CPU has it) against
//! (a) the generic `rk4_step` of `joint_derivative`, bit for bit, and (b) a straightforward
//! nalgebra RK4 of (7) and (8) written here from the equations (explicit skew matrices, the gravity
//! gradient as a matrix), to 1e-13 relative, on random states, inputs and sensor errors.
use nalgebra::{Matrix3, Vector3};
use sins::model::dcm_from_angles;
use sins::model::rk4_step;
use sins::model::AffineError;
use sins::model::NavState;
use sins::model::{joint_derivative, joint_rk4_step, DrivenInputs, ErrorState, SensorErrors};
use sins::{BodyInputs, Gravity};

/// A small deterministic generator (xorshift64*), uniform in [-1, 1).
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        bits as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn vector(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::new(self.next(), self.next(), self.next()) * scale
    }

    fn matrix(&mut self, scale: f64) -> Matrix3<f64> {
        Matrix3::from_fn(|_, _| self.next() * scale)
    }
}

/// A state along a plausible flight: a few hundred km from the launch point, km/s, any attitude,
/// errors of metres, m/s and milliradians.
fn random_state(rng: &mut Random) -> (NavState, ErrorState) {
    let nominal = NavState {
        r_m: rng.vector(3e5),
        v_m_s: rng.vector(2e3),
        a: dcm_from_angles(&rng.vector(std::f64::consts::PI)),
    };
    let error = ErrorState { dv_m_s: rng.vector(5.0), dr_m: rng.vector(50.0), da: rng.matrix(1e-3) };
    (nominal, error)
}

fn random_sensors(rng: &mut Random) -> SensorErrors {
    SensorErrors {
        accelerometer: AffineError { bias: rng.vector(1e-2), matrix: rng.matrix(1e-3) },
        gyro: AffineError { bias: rng.vector(1e-5), matrix: rng.matrix(1e-3) },
    }
}

fn random_inputs(rng: &mut Random) -> BodyInputs {
    BodyInputs { accel_m_s2: rng.vector(30.0), rate_rad_s: rng.vector(0.5) }
}

fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// The joint state as one 30-vector, for the reference RK4.
type Flat = nalgebra::SVector<f64, 30>;

fn flatten((n, e): &(NavState, ErrorState)) -> Flat {
    let mut x = Flat::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(&n.r_m);
    x.fixed_rows_mut::<3>(3).copy_from(&n.v_m_s);
    x.fixed_rows_mut::<9>(6).copy_from_slice(n.a.as_slice());
    x.fixed_rows_mut::<3>(15).copy_from(&e.dv_m_s);
    x.fixed_rows_mut::<3>(18).copy_from(&e.dr_m);
    x.fixed_rows_mut::<9>(21).copy_from_slice(e.da.as_slice());
    x
}

/// The reference right-hand side of (7) and (8), from the equations of docs/METHOD.md.
fn reference_rate(x: &Flat, truth: &BodyInputs, sensors: &SensorErrors, gravity: &Gravity) -> Flat {
    let (r, v) = (x.fixed_rows::<3>(0).into_owned(), x.fixed_rows::<3>(3).into_owned());
    let a = Matrix3::from_column_slice(x.fixed_rows::<9>(6).as_slice());
    let (dv, dr) = (x.fixed_rows::<3>(15).into_owned(), x.fixed_rows::<3>(18).into_owned());
    let da = Matrix3::from_column_slice(x.fixed_rows::<9>(21).as_slice());
    let (w, omega) = (truth.accel_m_s2, truth.rate_rad_s);
    let dw = sensors.accelerometer.bias + sensors.accelerometer.matrix * w;
    let domega = sensors.gyro.bias + sensors.gyro.matrix * omega;
    let rho = r - gravity.earth_center_m;
    let distance = rho.norm();
    let g = -gravity.mu_m3_s2 / distance.powi(3) * rho;
    let gradient = -gravity.mu_m3_s2 / distance.powi(3)
        * (Matrix3::identity() - 3.0 * rho * rho.transpose() / (distance * distance));
    let mut out = Flat::zeros();
    out.fixed_rows_mut::<3>(0).copy_from(&v);
    out.fixed_rows_mut::<3>(3).copy_from(&(a * w + g));
    out.fixed_rows_mut::<9>(6).copy_from_slice((a * skew(&omega)).as_slice());
    out.fixed_rows_mut::<3>(15).copy_from(&(a * dw + da * w + gradient * dr));
    out.fixed_rows_mut::<3>(18).copy_from(&dv);
    out.fixed_rows_mut::<9>(21).copy_from_slice((a * skew(&domega) + da * skew(&omega)).as_slice());
    out
}

fn reference_step(x: &Flat, h: f64, inputs: &[BodyInputs; 3], sensors: &SensorErrors, gravity: &Gravity) -> Flat {
    let f = |x: &Flat, i: &BodyInputs| reference_rate(x, i, sensors, gravity);
    let k1 = f(x, &inputs[0]);
    let k2 = f(&(x + 0.5 * h * k1), &inputs[1]);
    let k3 = f(&(x + 0.5 * h * k2), &inputs[1]);
    let k4 = f(&(x + h * k3), &inputs[2]);
    x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
}

/// The largest difference of each block (R, V, A, dV, dR, dA) relative to that block's size.
fn largest_relative_difference(fast: &Flat, reference: &Flat) -> f64 {
    [(0, 3), (3, 3), (6, 9), (15, 3), (18, 3), (21, 9)]
        .iter()
        .map(|&(start, len)| {
            let (f, r) = (fast.rows(start, len), reference.rows(start, len));
            (f - r).amax() / r.amax()
        })
        .fold(0.0, f64::max)
}

fn check_random_steps(gravity: &Gravity, seed: u64) {
    let mut rng = Random(seed);
    let mut worst = 0.0_f64;
    for _ in 0..200 {
        let (x, sensors) = (random_state(&mut rng), random_sensors(&mut rng));
        let inputs = [random_inputs(&mut rng), random_inputs(&mut rng), random_inputs(&mut rng)];
        let driven: [DrivenInputs; 3] = inputs.map(|i| sensors.drive(&i));
        let h = 0.001 + 0.05 * rng.next().abs();
        let mut fast = x;
        joint_rk4_step(&mut fast, h, &inputs, &sensors, gravity);
        assert_eq!(fast, rk4_step(&x, h, &driven, |x, d| joint_derivative(x, d, gravity)), "bit-identical to rk4_step");
        let reference = reference_step(&flatten(&x), h, &inputs, &sensors, gravity);
        worst = worst.max(largest_relative_difference(&flatten(&fast), &reference));
    }
    println!("largest relative difference from the nalgebra reference: {worst:.2e}");
    assert!(worst < 1e-13, "{worst:e}");
}

#[test]
fn one_step_matches_the_generic_step_exactly_and_the_reference_to_1e_13() {
    check_random_steps(&Gravity::default(), 0x5eed_0001);
    check_random_steps(&Gravity::geocentric(), 0x5eed_0002);
}

#[test]
fn without_gravity_too() {
    let mut rng = Random(0x5eed_0003);
    for _ in 0..50 {
        let (x, sensors) = (random_state(&mut rng), random_sensors(&mut rng));
        let inputs = [(); 3].map(|()| random_inputs(&mut rng));
        let driven = inputs.map(|i| sensors.drive(&i));
        let mut fast = x;
        joint_rk4_step(&mut fast, 0.01, &inputs, &sensors, &Gravity::OFF);
        assert_eq!(fast, rk4_step(&x, 0.01, &driven, |x, d| joint_derivative(x, d, &Gravity::OFF)));
    }
}

#[test]
fn ten_thousand_steps_stay_bit_identical() {
    let mut rng = Random(0x5eed_0004);
    let (start, sensors, gravity) = (random_state(&mut rng), random_sensors(&mut rng), Gravity::default());
    let (mut fast, mut generic) = (start, start);
    let h = 0.001;
    for k in 0..10_000 {
        let t = f64::from(k) * h;
        // Smooth inputs, so the run is a flight and not noise.
        let at = |t: f64| BodyInputs {
            accel_m_s2: Vector3::new(10.0 * (0.3 * t).sin(), 9.8 + t.cos(), 0.5 * t),
            rate_rad_s: Vector3::new(0.1 * (0.7 * t).cos(), 0.05, -0.02 * t.sin()),
        };
        let inputs = [at(t), at(t + 0.5 * h), at(t + h)];
        let driven = inputs.map(|i| sensors.drive(&i));
        joint_rk4_step(&mut fast, h, &inputs, &sensors, &gravity);
        generic = rk4_step(&generic, h, &driven, |x, d| joint_derivative(x, d, &gravity));
    }
    assert_eq!(fast, generic);
}

/// The article's 66 s at h = 1 ms with the flight tabulated every h/2 (as in `benches/crit_rk4.rs`),
/// stepped with the fast step on the library's grid: the final state of `final_linear_state`, bit
/// for bit.
#[test]
fn the_article_flight_with_the_fast_step_is_final_linear_state() {
    let mut p = sins::article::article_example().to_problem().expect("the embedded example is valid");
    p.step_s = 0.001;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let samples = (p.duration_s / (0.5 * p.step_s)).round() as usize + 1;
    let t: Vec<f64> = (0..samples).map(|i| i as f64 * 0.5 * p.step_s).collect();
    let inputs: Vec<BodyInputs> = t.iter().map(|&t| p.flight.sample(t)).collect();
    let accel: Vec<[f64; 3]> = inputs.iter().map(|i| i.accel_m_s2.into()).collect();
    let rate: Vec<[f64; 3]> = inputs.iter().map(|i| i.rate_rad_s.into()).collect();
    p.flight = sins::Flight::Table(sins::FlightTable::new(&t, &accel, &rate).expect("valid table"));
    let grid = p.validate().expect("a valid problem");
    let (sensors, gravity) = (p.sensor_errors(), p.gravity);
    let mut x = (p.initial_state(), p.initial_error_state());
    let mut cursor = 0;
    for k in 0..grid.steps {
        let h = if k + 1 == grid.steps { grid.last_step_s } else { grid.step_s };
        let inputs = p.flight.step_inputs(&mut cursor, grid.time_s(k), h);
        joint_rk4_step(&mut x, h, &inputs, &sensors, &gravity);
    }
    assert_eq!(x, p.final_linear_state().expect("runs"));
}
