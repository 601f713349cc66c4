//! One RK4 step of the joint system (7) and (8) with AVX2, one 256-bit register per 3-vector and
//! per DCM column (`[x, y, z, 0]`), for CPUs that have it (checked at run time by
//! [`super::joint_rk4_step`]; the wheel is built for baseline x86-64). The whole step is one
//! function, so that the state stays in registers (or aligned spills) through the four stages.
//!
//! The arithmetic is that of the nalgebra code of [`super::joint_derivative`], operation for
//! operation and in the same order (nalgebra's `M v` is `(m0 v0 + m1 v1) + m2 v2` over the columns
//! `m_j`, a dot product is `(p0 + p1) + p2`): no lane mixes with another and nothing is contracted
//! into a multiply-add, so both give bit-identical results (`tests/step_speed.rs` checks it).
use super::{ErrorState, SensorErrors};
use crate::model::AffineError;
use crate::model::BodyInputs;
use crate::model::Gravity;
use crate::model::NavState;
use nalgebra::{Matrix3, Vector3};
use std::arch::x86_64::{
    __m256d, _mm256_add_pd, _mm256_castpd128_pd256, _mm256_castpd256_pd128, _mm256_extractf128_pd,
    _mm256_insertf128_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_setzero_pd, _mm256_store_pd, _mm256_sub_pd, _mm_add_sd,
    _mm_cvtsd_f64, _mm_load_sd, _mm_loadu_pd, _mm_store_sd, _mm_storeu_pd, _mm_unpackhi_pd,
};

/// Three consecutive `f64` at `p` into lanes 0..2 (lane 3 zero), as a pair and a single: never
/// past the third entry, and each load matches a store of [`store3`], so it is forwarded.
///
/// # Safety
/// `p` must be valid for reading three `f64`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn load3(p: *const f64) -> __m256d {
    unsafe { _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(p)), _mm_load_sd(p.add(2))) }
}

/// Lanes 0..2 to three consecutive `f64` at `p`, as a pair and a single.
///
/// # Safety
/// `p` must be valid for writing three `f64`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn store3(p: *mut f64, v: __m256d) {
    unsafe {
        _mm_storeu_pd(p, _mm256_castpd256_pd128(v));
        _mm_store_sd(p.add(2), _mm256_extractf128_pd::<1>(v));
    }
}

/// The columns of a DCM (nalgebra stores them one after the other).
#[inline]
#[target_feature(enable = "avx2")]
fn columns(m: &Matrix3<f64>) -> [__m256d; 3] {
    let p = m.as_ptr();
    // SAFETY: column j is the three entries at 3 j of the nine.
    unsafe { [load3(p), load3(p.add(3)), load3(p.add(6))] }
}

#[inline]
#[target_feature(enable = "avx2")]
fn vector(v: &Vector3<f64>) -> __m256d {
    // SAFETY: a Vector3 is three contiguous entries.
    unsafe { load3(v.as_ptr()) }
}

/// Each component of `v` in all four lanes.
#[inline]
#[target_feature(enable = "avx2")]
fn splats(v: &Vector3<f64>) -> [__m256d; 3] {
    [_mm256_set1_pd(v.x), _mm256_set1_pd(v.y), _mm256_set1_pd(v.z)]
}

#[inline]
#[target_feature(enable = "avx2")]
fn add(a: __m256d, b: __m256d) -> __m256d {
    _mm256_add_pd(a, b)
}

#[inline]
#[target_feature(enable = "avx2")]
fn sub(a: __m256d, b: __m256d) -> __m256d {
    _mm256_sub_pd(a, b)
}

#[inline]
#[target_feature(enable = "avx2")]
fn mul(a: __m256d, b: __m256d) -> __m256d {
    _mm256_mul_pd(a, b)
}

/// `(a0 b0 + a1 b1) + a2 b2`, nalgebra's order.
#[inline]
#[target_feature(enable = "avx2")]
fn dot(a: __m256d, b: __m256d) -> f64 {
    let p = mul(a, b);
    let (low, high) = (_mm256_castpd256_pd128(p), _mm256_extractf128_pd::<1>(p));
    _mm_cvtsd_f64(_mm_add_sd(_mm_add_sd(low, _mm_unpackhi_pd(low, low)), high))
}

/// `m v` from the columns of `m` and the splatted components of `v`, accumulated column by column.
#[inline]
#[target_feature(enable = "avx2")]
fn mul_vector(m: &[__m256d; 3], v: &[__m256d; 3]) -> __m256d {
    add(add(mul(m[0], v[0]), mul(m[1], v[1])), mul(m[2], v[2]))
}

/// `m skew(w)` by columns, as [`crate::model::mul_skew`].
#[inline]
#[target_feature(enable = "avx2")]
fn mul_skew(m: &[__m256d; 3], w: &[__m256d; 3]) -> [__m256d; 3] {
    let [c0, c1, c2] = *m;
    let [wx, wy, wz] = *w;
    [sub(mul(c1, wz), mul(c2, wy)), sub(mul(c2, wx), mul(c0, wz)), sub(mul(c0, wy), mul(c1, wx))]
}

/// The state of the joint system in lanes: `(R, V, A)` of (7) and `(dV, dR, dA)` of (8).
#[derive(Clone, Copy)]
struct State {
    r: __m256d,
    v: __m256d,
    a: [__m256d; 3],
    dv: __m256d,
    dr: __m256d,
    da: [__m256d; 3],
}

/// The inputs of one stage time, each component splatted: `W`, `omega` and the sensor errors
/// `dW = b_a + M_a W`, `d omega = b_g + M_g omega` (as `SensorErrors::drive`, computed here in
/// lanes rather than by nalgebra: 961 instead of 1044 instructions a step, 81 instead of 84 ns).
#[derive(Clone, Copy)]
struct Splats {
    w: [__m256d; 3],
    omega: [__m256d; 3],
    dw: [__m256d; 3],
    domega: [__m256d; 3],
}

/// A triad's `(b, M)` in lanes.
#[derive(Clone, Copy)]
struct Affine {
    bias: __m256d,
    matrix: [__m256d; 3],
}

/// Four lanes in memory, aligned, to splat from.
#[repr(C, align(32))]
struct Lanes([f64; 4]);

impl Affine {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(e: &AffineError) -> Self {
        Self { bias: vector(&e.bias), matrix: columns(&e.matrix) }
    }

    /// `b + M x`, each component splatted (through memory: a broadcast from memory uses a load
    /// port, a lane permute the shuffle port the rest of the step keeps busy).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn error(&self, x: &[__m256d; 3]) -> [__m256d; 3] {
        let mut e = Lanes([0.0; 4]);
        // SAFETY: four aligned entries.
        unsafe { _mm256_store_pd(e.0.as_mut_ptr(), add(self.bias, mul_vector(&self.matrix, x))) };
        [_mm256_set1_pd(e.0[0]), _mm256_set1_pd(e.0[1]), _mm256_set1_pd(e.0[2])]
    }
}

impl Splats {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(truth: &BodyInputs, accelerometer: &Affine, gyro: &Affine) -> Self {
        let (w, omega) = (splats(&truth.accel_m_s2), splats(&truth.rate_rad_s));
        Self { w, omega, dw: accelerometer.error(&w), domega: gyro.error(&omega) }
    }
}

impl State {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn load(x: &(NavState, ErrorState)) -> Self {
        let (n, e) = x;
        Self {
            r: vector(&n.r_m),
            v: vector(&n.v_m_s),
            a: columns(&n.a),
            dv: vector(&e.dv_m_s),
            dr: vector(&e.dr_m),
            da: columns(&e.da),
        }
    }

    /// Writes the state over `x`, each 3-vector and DCM column as the pair and single that
    /// [`State::load`] reads back at the next step (so the CPU forwards them).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn store(&self, x: &mut (NavState, ErrorState)) {
        let (n, e) = x;
        // SAFETY: each pointer is to three entries of a 3-vector or of a DCM column.
        unsafe {
            store3(n.r_m.as_mut_ptr(), self.r);
            store3(n.v_m_s.as_mut_ptr(), self.v);
            let a = n.a.as_mut_ptr();
            for j in 0..3 {
                store3(a.add(3 * j), self.a[j]);
            }
            store3(e.dv_m_s.as_mut_ptr(), self.dv);
            store3(e.dr_m.as_mut_ptr(), self.dr);
            let da = e.da.as_mut_ptr();
            for j in 0..3 {
                store3(da.add(3 * j), self.da[j]);
            }
        }
    }

    /// `self + h k`, as the `OdeState` impls of `NavState` and `ErrorState`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        let h = _mm256_set1_pd(h);
        let step = |x: __m256d, k: __m256d| add(x, mul(h, k));
        Self {
            r: step(self.r, k.r),
            v: step(self.v, k.v),
            a: [step(self.a[0], k.a[0]), step(self.a[1], k.a[1]), step(self.a[2], k.a[2])],
            dv: step(self.dv, k.dv),
            dr: step(self.dr, k.dr),
            da: [step(self.da[0], k.da[0]), step(self.da[1], k.da[1]), step(self.da[2], k.da[2])],
        }
    }

    /// The right-hand side of (7) and (8) together, as [`super::joint_derivative`].
    #[inline]
    #[target_feature(enable = "avx2")]
    fn rate(&self, d: &Splats, gravity: &Gravity) -> Self {
        // Gravity and its error, as Gravity::acceleration_and_error.
        let (g, dg) = if gravity.mu_m3_s2 == 0.0 {
            (_mm256_setzero_pd(), _mm256_setzero_pd())
        } else {
            let rho = sub(self.r, vector(&gravity.earth_center_m));
            let r2 = dot(rho, rho);
            let mu_r3 = gravity.mu_m3_s2 / (r2 * r2.sqrt());
            let along = 3.0 * dot(rho, self.dr) / r2;
            (
                mul(_mm256_set1_pd(-mu_r3), rho),
                mul(_mm256_set1_pd(mu_r3), sub(mul(_mm256_set1_pd(along), rho), self.dr)),
            )
        };
        let (a_domega, da_omega) = (mul_skew(&self.a, &d.domega), mul_skew(&self.da, &d.omega));
        Self {
            r: self.v,
            v: add(mul_vector(&self.a, &d.w), g),
            a: mul_skew(&self.a, &d.omega),
            dv: add(add(mul_vector(&self.a, &d.dw), mul_vector(&self.da, &d.w)), dg),
            dr: self.dv,
            da: [add(a_domega[0], da_omega[0]), add(a_domega[1], da_omega[1]), add(a_domega[2], da_omega[2])],
        }
    }
}

/// One RK4 step of the joint system over `x`, bit-identical to
/// `*x = rk4_step(x, h, &driven, |x, d| joint_derivative(x, d, gravity))` with `driven` the inputs
/// through `SensorErrors::drive`: the same operations combined in the same order, with the state
/// in registers from the first stage to the last.
#[target_feature(enable = "avx2")]
pub(super) fn joint_rk4_step(
    x: &mut (NavState, ErrorState),
    h_s: f64,
    inputs: &[BodyInputs; 3],
    sensors: &SensorErrors,
    gravity: &Gravity,
) {
    let x0 = State::load(x);
    let (accelerometer, gyro) = (Affine::new(&sensors.accelerometer), Affine::new(&sensors.gyro));
    let start = Splats::new(&inputs[0], &accelerometer, &gyro);
    let middle = Splats::new(&inputs[1], &accelerometer, &gyro);
    let end = Splats::new(&inputs[2], &accelerometer, &gyro);
    let k1 = x0.rate(&start, gravity);
    let k2 = x0.add_scaled(&k1, 0.5 * h_s).rate(&middle, gravity);
    let k3 = x0.add_scaled(&k2, 0.5 * h_s).rate(&middle, gravity);
    let k4 = x0.add_scaled(&k3, h_s).rate(&end, gravity);
    x0.add_scaled(&k1, h_s / 6.0)
        .add_scaled(&k2, h_s / 3.0)
        .add_scaled(&k3, h_s / 3.0)
        .add_scaled(&k4, h_s / 6.0)
        .store(x);
}
