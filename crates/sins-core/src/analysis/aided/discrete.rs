//! One RK4 step of the aided covariance's state as a discrete linear model (docs/METHOD.md
//! sections 8 and 10): `x+ = Phi x + w`, `Cov(w) = Q`.
//!
//! # How
//! Over a step the constants are constant and each bias is its exact projection on the step's
//! straight lines, `m0 + l m1` ([`crate::model::BiasStep`]), so the navigation error at the step's
//! end is linear in its start, the constants, each bias's `(m0, m1)`, the white noise held over the
//! step and the present values' forcing. RK4 of the navigation rows of that map (`Y`, 9 rows, one
//! column per input, starting from `[I 0]`) along the same nominal as every run gives all of them
//! at once; `Phi`'s navigation rows are `Y` with each bias's `(m0, m1)` columns folded by their
//! means `alpha0 b`, `alpha1 b`, and a bias row is `alpha2`. `Q` is the white noise's covariance
//! by RK4 of the Lyapunov equation over the step (the same propagation as
//! [`crate::analysis::NoiseCovariance`], exact for a double integrator) plus each bias's step noise
//! through its `(m0, m1)` columns. No allocation per step.
use crate::analysis::{BiasSlot, StateLayout, NAV_STATES};
use crate::model::{derivative_with_gravity, skew, BiasStep, Gravity, NavState, OdeState, Triad};
use crate::run::{LinearParameters, ParameterJacobian, Step};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

/// `x += h k`, element by element.
#[inline]
fn axpy(x: &mut [f64], h: f64, k: &[f64]) {
    for (x, k) in x.iter_mut().zip(k) {
        *x += h * k;
    }
}

/// `(phi, dV, dR)`'s covariance or a 9x9 block.
pub(crate) type Nav9 = SMatrix<f64, NAV_STATES, NAV_STATES>;

/// A constant's forcing: `d_omega` or `dW = b + M x` (x the rate or the specific force), SI.
#[derive(Debug, Clone, Copy)]
struct Forcing {
    gyro: bool,
    b: Vector3<f64>,
    m: Matrix3<f64>,
}

impl Forcing {
    fn of(j: &[f64], gyro: bool) -> Self {
        // Linear parameters: b_a 0..3, M_a 3..12, b_g 12..15, M_g 15..24 (row-major).
        let o = if gyro { 12 } else { 0 };
        Self { gyro, b: Vector3::new(j[o], j[o + 1], j[o + 2]), m: Matrix3::from_row_slice(&j[o + 3..o + 12]) }
    }

    /// `(phi', dV')` it adds for the attitude `a` at the rate `w` and specific force `f`.
    #[inline]
    fn apply(&self, a: &Matrix3<f64>, w: &Vector3<f64>, f: &Vector3<f64>) -> (Vector3<f64>, bool) {
        let x = if self.gyro { w } else { f };
        (a * (self.b + self.m * x), self.gyro)
    }
}

/// The nominal at one RK4 stage, and where the step's line is (-1, 0, 1).
#[derive(Debug, Clone, Copy)]
struct Stage {
    a: Matrix3<f64>,
    rate: Vector3<f64>,
    force: Vector3<f64>,
    gradient: Matrix3<f64>,
    line: f64,
}

/// The columns of `Y`.
#[derive(Debug, Clone, Copy)]
struct Columns {
    constants: usize,
    m0: usize,
    m1: usize,
    white: usize,
    det: usize,
    count: usize,
}

/// What `Y`'s derivative needs.
struct Inputs {
    biases: Vec<BiasSlot>,
    forcing: Vec<Forcing>,
    present: [Forcing; 2],
    columns: Columns,
    gravity: Gravity,
}

/// The discrete model of the current step, recomputed by [`Discrete::advance`].
pub(crate) struct Discrete {
    /// States.
    pub d: usize,
    model: Inputs,
    /// White noise PSD per axis: gyro x, y, z, then accelerometer x, y, z.
    white_psd: [f64; 6],
    // RK4 buffers: Y and the stage derivatives.
    y: DMatrix<f64>,
    stage_y: DMatrix<f64>,
    k: [DMatrix<f64>; 4],
    /// `Phi`'s navigation rows transposed (d x 9).
    pub phi_nav_t: DMatrix<f64>,
    cache_h_s: f64,
    steps: Vec<BiasStep>,
    /// The nominal at the step's end.
    pub nominal: NavState,
    /// `Phi`'s navigation rows (9 x d).
    pub phi_nav: DMatrix<f64>,
    /// `Phi`'s diagonal below the navigation rows (1 for a constant, `alpha2` for a bias), d - 9.
    pub diagonal: DVector<f64>,
    /// The present values' effect on the navigation error over the step (added to the mean).
    pub present_response: SMatrix<f64, NAV_STATES, 1>,
    /// The white noise's covariance over the step (continuous, as the Lyapunov equation), total
    /// and per axis (zero for an axis without noise).
    pub white_q: Nav9,
    pub white_q_axis: [Nav9; 6],
    per_axis: bool,
}

impl Discrete {
    /// For `layout`, the constants' Jacobian `jacobian` (article to linear parameters, at the
    /// mean), the present values `present` (linear), the noise's white PSDs, starting at `nominal`.
    /// `per_axis`: also each white axis's `Q` alone (the budget).
    pub(crate) fn new(
        layout: &StateLayout,
        jacobian: &ParameterJacobian,
        present: &LinearParameters,
        white_psd: [f64; 6],
        gravity: Gravity,
        nominal: NavState,
        per_axis: bool,
    ) -> Self {
        let d = layout.dim();
        let nc = layout.constants.len();
        let nb = layout.biases.len();
        let forcing = layout
            .constants
            .iter()
            .map(|&j| Forcing::of(jacobian.column(j).as_slice(), (12..24).contains(&j)))
            .collect();
        let columns = Columns {
            constants: NAV_STATES,
            m0: NAV_STATES + nc,
            m1: NAV_STATES + nc + nb,
            white: NAV_STATES + nc + 2 * nb,
            det: NAV_STATES + nc + 2 * nb + 6,
            count: NAV_STATES + nc + 2 * nb + 7,
        };
        let zeros = || DMatrix::zeros(NAV_STATES, columns.count);
        Self {
            d,
            model: Inputs {
                biases: layout.biases.clone(),
                forcing,
                present: [Forcing::of(present.as_slice(), false), Forcing::of(present.as_slice(), true)],
                columns,
                gravity,
            },
            white_psd,
            phi_nav_t: DMatrix::zeros(d, NAV_STATES),
            y: zeros(),
            stage_y: zeros(),
            k: [zeros(), zeros(), zeros(), zeros()],
            cache_h_s: f64::NAN,
            steps: Vec::new(),
            nominal,
            phi_nav: DMatrix::zeros(NAV_STATES, d),
            diagonal: DVector::from_element(d - NAV_STATES, 1.0),
            present_response: SMatrix::zeros(),
            white_q: Nav9::zeros(),
            white_q_axis: [Nav9::zeros(); 6],
            per_axis,
        }
    }

    /// `Y`'s columns of the white noise (9 x 6: gyro x, y, z, accelerometer x, y, z): the response
    /// to a unit white input held over the step (the Monte Carlo's draw).
    pub(crate) fn white_response(&self) -> nalgebra::DMatrixView<'_, f64> {
        self.y.columns(self.model.columns.white, 6)
    }

    /// `Y`'s `(m0, m1)` columns of every bias (9 x biases each).
    pub(crate) fn bias_blocks(&self) -> (nalgebra::DMatrixView<'_, f64>, nalgebra::DMatrixView<'_, f64>) {
        let (c, nb) = (self.model.columns, self.model.biases.len());
        (self.y.columns(c.m0, nb), self.y.columns(c.m1, nb))
    }
}

impl Inputs {
    /// The nominal's stage at `n` with the flight's `inputs` there, and its derivative.
    fn stage(&self, n: &NavState, inputs: &crate::model::BodyInputs, line: f64) -> (Stage, NavState) {
        let (g, gradient) = self.gravity.acceleration_and_gradient(&n.r_m);
        let derivative = derivative_with_gravity(n, inputs, &g);
        (Stage { a: n.a, rate: inputs.rate_rad_s, force: inputs.accel_m_s2, gradient, line }, derivative)
    }

    /// `k = F Y + G` at `stage`.
    fn derivative(&self, y: &DMatrix<f64>, s: &Stage, k: &mut DMatrix<f64>) {
        let sk = skew(&(s.a * s.force));
        let g = &s.gradient;
        let c = self.columns;
        let (ys, ks) = (y.as_slice(), k.as_mut_slice());
        for col in 0..c.count {
            let x = &ys[9 * col..9 * col + 9];
            let o = &mut ks[9 * col..9 * col + 9];
            let (phi, dr) = (Vector3::new(x[0], x[1], x[2]), Vector3::new(x[6], x[7], x[8]));
            let dv = -sk * phi + g * dr;
            o[..3].fill(0.0);
            o[3..6].copy_from_slice(dv.as_slice());
            o[6..9].copy_from_slice(&x[3..6]);
        }
        let mut add = |col: usize, v: &Vector3<f64>, gyro: bool| {
            let off = 9 * col + if gyro { 0 } else { 3 };
            for i in 0..3 {
                ks[off + i] += v[i];
            }
        };
        for (q, f) in self.forcing.iter().enumerate() {
            let (v, gyro) = f.apply(&s.a, &s.rate, &s.force);
            add(c.constants + q, &v, gyro);
        }
        for (q, b) in self.biases.iter().enumerate() {
            let axis = s.a.column(b.model.axis).into_owned();
            let gyro = b.model.triad == Triad::Gyro;
            add(c.m0 + q, &axis, gyro);
            add(c.m1 + q, &(s.line * axis), gyro);
        }
        for axis in 0..6 {
            add(c.white + axis, &s.a.column(axis % 3).into_owned(), axis < 3);
        }
        for f in &self.present {
            let (v, gyro) = f.apply(&s.a, &s.rate, &s.force);
            add(c.det, &v, gyro);
        }
    }
}

impl Discrete {
    /// The Lyapunov derivative `F Q + Q F^T + B q B^T` at `stage` for the white PSDs `psd`.
    fn lyapunov(s: &Stage, q: &Nav9, psd: &[f64; 6]) -> Nav9 {
        let mut f = Nav9::zeros();
        f.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-skew(&(s.a * s.force))));
        f.fixed_view_mut::<3, 3>(3, 6).copy_from(&s.gradient);
        f.fixed_view_mut::<3, 3>(6, 3).copy_from(&Matrix3::identity());
        let fq = f * q;
        let mut out = fq + fq.transpose();
        for (block, offset) in [(0, 0), (3, 3)] {
            let d = Matrix3::from_diagonal(&Vector3::new(psd[offset], psd[offset + 1], psd[offset + 2]));
            if d != Matrix3::zeros() {
                let mut b = out.fixed_view_mut::<3, 3>(block, block);
                b += s.a * d * s.a.transpose();
            }
        }
        out
    }

    /// Advances over `step`: the nominal, `Y`, then `Phi`, the white `Q` and the bias steps.
    pub(crate) fn advance(&mut self, step: &Step) {
        let h = step.h_s;
        if h != self.cache_h_s {
            self.cache_h_s = h;
            self.steps = self.model.biases.iter().map(|b| BiasStep::new(h, b.model.decay_per_s, b.model.psd)).collect();
        }
        // The nominal's RK4 (the same operations as every run's) and its four stages.
        let n0 = self.nominal;
        let [i0, i1, i2] = &step.inputs;
        let (s1, k1) = self.model.stage(&n0, i0, -1.0);
        let n2 = n0.add_scaled(&k1, 0.5 * h);
        let (s2, k2) = self.model.stage(&n2, i1, 0.0);
        let n3 = n0.add_scaled(&k2, 0.5 * h);
        let (s3, k3) = self.model.stage(&n3, i1, 0.0);
        let n4 = n0.add_scaled(&k3, h);
        let (s4, k4) = self.model.stage(&n4, i2, 1.0);
        self.nominal =
            n0.add_scaled(&k1, h / 6.0).add_scaled(&k2, h / 3.0).add_scaled(&k3, h / 3.0).add_scaled(&k4, h / 6.0);

        // Y from [I 0]: the RK4 of the linear map of the inputs.
        self.y.fill(0.0);
        for i in 0..NAV_STATES {
            self.y[(i, i)] = 1.0;
        }
        let stages = [s1, s2, s3, s4];
        let fractions = [0.5 * h, 0.5 * h, h];
        for (i, s) in stages.iter().enumerate() {
            if i == 0 {
                self.model.derivative(&self.y, s, &mut self.k[0]);
            } else {
                self.stage_y.copy_from(&self.y);
                axpy(self.stage_y.as_mut_slice(), fractions[i - 1], self.k[i - 1].as_slice());
                self.model.derivative(&self.stage_y, s, &mut self.k[i]);
            }
        }
        for (kk, w) in self.k.iter().zip([h / 6.0, h / 3.0, h / 3.0, h / 6.0]) {
            axpy(self.y.as_mut_slice(), w, kk.as_slice());
        }

        // Phi: the navigation rows (each bias's (m0, m1) folded by their means), the diagonal.
        let c = self.model.columns;
        self.phi_nav.columns_mut(0, c.m0).copy_from(&self.y.columns(0, c.m0));
        for (q, (b, st)) in self.model.biases.iter().zip(&self.steps).enumerate() {
            let col = self.y.column(c.m0 + q) * st.alpha[0] + self.y.column(c.m1 + q) * st.alpha[1];
            self.phi_nav.column_mut(b.state).copy_from(&col);
            self.diagonal[b.state - NAV_STATES] = st.alpha[2];
        }
        self.present_response.copy_from(&self.y.column(c.det));
        self.phi_nav.transpose_to(&mut self.phi_nav_t);

        // The white noise's Q over the step: RK4 of the Lyapunov equation from zero.
        let lyapunov_step = |psd: &[f64; 6]| -> Nav9 {
            let zero = Nav9::zeros();
            let l1 = Self::lyapunov(&s1, &zero, psd);
            let l2 = Self::lyapunov(&s2, &(zero + 0.5 * h * l1), psd);
            let l3 = Self::lyapunov(&s3, &(zero + 0.5 * h * l2), psd);
            let l4 = Self::lyapunov(&s4, &(zero + h * l3), psd);
            zero + (h / 6.0) * l1 + (h / 3.0) * l2 + (h / 3.0) * l3 + (h / 6.0) * l4
        };
        if self.white_psd.iter().any(|q| *q > 0.0) {
            self.white_q = lyapunov_step(&self.white_psd);
            if self.per_axis {
                for axis in 0..6 {
                    let mut one = [0.0; 6];
                    one[axis] = self.white_psd[axis];
                    self.white_q_axis[axis] = if one[axis] > 0.0 { lyapunov_step(&one) } else { Nav9::zeros() };
                }
            }
        }
    }

    /// Adds to `q` (d x d, zeroed by the caller) the step's process noise: the white noise on the
    /// navigation rows (`white`, masked by `nav_rows`) and the step noise of the biases `take`
    /// accepts (index into the layout's biases).
    pub(crate) fn add_noise(
        &self,
        q: &mut DMatrix<f64>,
        white: &Nav9,
        nav_rows: &[bool],
        take: impl Fn(usize) -> bool,
    ) {
        for i in 0..NAV_STATES {
            for j in 0..NAV_STATES {
                if nav_rows[i] && nav_rows[j] {
                    q[(i, j)] += white[(i, j)];
                }
            }
        }
        let c = self.model.columns;
        for (k, (b, st)) in self.model.biases.iter().zip(&self.steps).enumerate() {
            if !take(k) {
                continue;
            }
            let (g0, g1) = (self.y.column(c.m0 + k), self.y.column(c.m1 + k));
            let m = &st.covariance;
            for i in 0..NAV_STATES {
                if !nav_rows[i] {
                    continue;
                }
                for j in 0..NAV_STATES {
                    if nav_rows[j] {
                        q[(i, j)] += m[0][0] * g0[i] * g0[j]
                            + m[0][1] * (g0[i] * g1[j] + g1[i] * g0[j])
                            + m[1][1] * g1[i] * g1[j];
                    }
                }
                let cross = m[0][2] * g0[i] + m[1][2] * g1[i];
                q[(i, b.state)] += cross;
                q[(b.state, i)] += cross;
            }
            q[(b.state, b.state)] += m[2][2];
        }
    }
}

/// One step's discrete model as the filter's Monte Carlo reads it (from a live [`Discrete`] or
/// from [`StepModels`]).
pub(crate) struct StepView<'a> {
    /// `Phi`'s navigation rows, 9 x d.
    pub phi_nav: nalgebra::DMatrixView<'a, f64>,
    /// `Phi`'s diagonal below them.
    pub diagonal: &'a [f64],
    /// The present values' response.
    pub present: &'a [f64],
    /// The response to unit white inputs held over the step, 9 x 6.
    pub white: nalgebra::DMatrixView<'a, f64>,
    /// The biases' `(m0, m1)` responses, 9 x biases each.
    pub m0: nalgebra::DMatrixView<'a, f64>,
    pub m1: nalgebra::DMatrixView<'a, f64>,
    /// Each bias's step-noise factor `L` (row-major 3 x 3).
    pub factors: &'a [f64],
    /// The step's length, s.
    pub h_s: f64,
}

impl Discrete {
    /// The view of the current step.
    pub(crate) fn view<'a>(&'a self, factors: &'a [f64], h_s: f64) -> StepView<'a> {
        let (m0, m1) = self.bias_blocks();
        StepView {
            phi_nav: self.phi_nav.columns(0, self.d),
            diagonal: self.diagonal.as_slice(),
            present: self.present_response.as_slice(),
            white: self.white_response(),
            m0,
            m1,
            factors,
            h_s,
        }
    }

    /// The biases' step-noise factors of the current step, row-major 3 x 3 each.
    pub(crate) fn factors(&self) -> Vec<f64> {
        self.steps.iter().flat_map(|s| s.cholesky().into_iter().flatten()).collect()
    }
}

/// Every step's discrete model, recorded once by the covariance for the Monte Carlo's units.
#[derive(Debug, Clone, Default)]
pub(crate) struct StepModels {
    /// Per step: `Phi`'s navigation rows, the diagonal, the present response, the white
    /// response, the biases' `m0`, `m1` and factors, flat.
    data: Vec<f64>,
    stride: usize,
    d: usize,
    nb: usize,
    /// Per step: its length, s.
    pub h_s: Vec<f64>,
    /// Per step: true at an output time.
    pub output: Vec<bool>,
    /// Per step: the grid step it ends (0 for a split point inside one).
    pub grid_step: Vec<usize>,
}

impl StepModels {
    /// Bytes per step for `d` states and `nb` biases.
    pub(crate) fn bytes_per_step(d: usize, nb: usize) -> usize {
        8 * Self::stride_of(d, nb)
    }

    fn stride_of(d: usize, nb: usize) -> usize {
        NAV_STATES * d + (d - NAV_STATES) + NAV_STATES + NAV_STATES * 6 + 2 * NAV_STATES * nb + 9 * nb
    }

    pub(crate) fn new(d: usize, nb: usize, steps: usize) -> Self {
        let stride = Self::stride_of(d, nb);
        Self { data: Vec::with_capacity(stride * steps), stride, d, nb, ..Self::default() }
    }

    /// Records the current step of `disc`.
    pub(crate) fn push(&mut self, disc: &Discrete, h_s: f64, output: bool, grid_step: usize) {
        let (m0, m1) = disc.bias_blocks();
        self.data.extend_from_slice(disc.phi_nav.as_slice());
        self.data.extend_from_slice(disc.diagonal.as_slice());
        self.data.extend_from_slice(disc.present_response.as_slice());
        self.data.extend(disc.white_response().iter());
        self.data.extend(m0.iter());
        self.data.extend(m1.iter());
        self.data.extend(disc.factors());
        self.h_s.push(h_s);
        self.output.push(output);
        self.grid_step.push(grid_step);
    }

    /// Number of steps recorded.
    pub(crate) fn len(&self) -> usize {
        self.h_s.len()
    }

    /// Step `k`.
    pub(crate) fn view(&self, k: usize) -> StepView<'_> {
        let (d, nb) = (self.d, self.nb);
        let mut rest = &self.data[k * self.stride..(k + 1) * self.stride];
        let mut take = |n: usize| {
            let (a, b) = rest.split_at(n);
            rest = b;
            a
        };
        let phi = take(NAV_STATES * d);
        let diagonal = take(d - NAV_STATES);
        let present = take(NAV_STATES);
        let white = take(NAV_STATES * 6);
        let m0 = take(NAV_STATES * nb);
        let m1 = take(NAV_STATES * nb);
        let factors = take(9 * nb);
        StepView {
            phi_nav: nalgebra::DMatrixView::from_slice(phi, NAV_STATES, d),
            diagonal,
            present,
            white: nalgebra::DMatrixView::from_slice(white, NAV_STATES, 6),
            m0: nalgebra::DMatrixView::from_slice(m0, NAV_STATES, nb),
            m1: nalgebra::DMatrixView::from_slice(m1, NAV_STATES, nb),
            factors,
            h_s: self.h_s[k],
        }
    }
}

/// `P <- Phi P Phi^T` in place for `Phi` whose first `n` rows are dense (`phi_nav`, n x d, and
/// its transpose `phi_nav_t`) and the rest diagonal (`diagonal`, d - n); `top` (n x d) and `left`
/// (d x n) are scratch space.
pub(crate) fn propagate(
    p: &mut DMatrix<f64>,
    phi_nav: &DMatrix<f64>,
    phi_nav_t: &DMatrix<f64>,
    diagonal: &DVector<f64>,
    top: &mut DMatrix<f64>,
    left: &mut DMatrix<f64>,
) {
    let (n, d) = phi_nav.shape();
    // Y = Phi P: the dense rows, the others scaled.
    top.gemm(1.0, phi_nav, p, 0.0);
    for i in n..d {
        let s = diagonal[i - n];
        if s != 1.0 {
            p.row_mut(i).scale_mut(s);
        }
    }
    p.rows_mut(0, n).copy_from(top);
    // P' = Y Phi^T: the dense columns, the others scaled.
    left.gemm(1.0, p, phi_nav_t, 0.0);
    for j in n..d {
        let s = diagonal[j - n];
        if s != 1.0 {
            p.column_mut(j).scale_mut(s);
        }
    }
    p.columns_mut(0, n).copy_from(left);
}

/// `V <- Phi V` for state vectors (columns of `v`); `top` is 9 x (columns of v).
pub(crate) fn propagate_vectors(
    v: &mut DMatrix<f64>,
    phi_nav: &DMatrix<f64>,
    diagonal: &DVector<f64>,
    top: &mut DMatrix<f64>,
) {
    let d = v.nrows();
    top.gemm(1.0, phi_nav, v, 0.0);
    for i in NAV_STATES..d {
        let s = diagonal[i - NAV_STATES];
        if s != 1.0 {
            v.row_mut(i).scale_mut(s);
        }
    }
    v.rows_mut(0, NAV_STATES).copy_from(top);
}
