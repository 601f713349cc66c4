//! The lane vector the kernels are written in: `L` runs' values of one quantity, and the
//! arithmetic on it lane by lane. Each lane does one IEEE operation of the scalar reference (`+`,
//! `-`, `*`, `/`, `sqrt`; nothing fused into a multiply-add), so a kernel that does the scalar
//! code's operations in its order gives each lane the scalar code's bits, on every path.
use std::ops::{Add, Div, Mul, Sub};

/// `[body(0), .., body(n - 1)]` built by a loop in place, not by a closure: the kernels' arrays
/// must be computed inside the `#[target_feature]` function, and closures handed to
/// `std::array::from_fn` are not reliably inlined into it (measured: they ran as separate
/// baseline functions, most of the time of a block).
macro_rules! array_in_place {
    ($n:expr, |$i:ident| $body:expr) => {{
        let mut out = [Default::default(); $n];
        for $i in 0..$n {
            out[$i] = $body;
        }
        out
    }};
}

pub(super) use array_in_place;

/// `L` runs' values of one quantity, one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub(super) struct Lanes<const L: usize>(pub(super) [f64; L]);

impl<const L: usize> Default for Lanes<L> {
    #[inline(always)]
    fn default() -> Self {
        Self([0.0; L])
    }
}

impl<const L: usize> Lanes<L> {
    /// `x` in every lane.
    #[inline(always)]
    pub(super) fn splat(x: f64) -> Self {
        Self([x; L])
    }

    #[inline(always)]
    pub(super) fn sqrt(self) -> Self {
        let mut out = self.0;
        for x in &mut out {
            *x = x.sqrt();
        }
        Self(out)
    }

    /// The larger of `self` and `|x|` for each `x` of `values`, lane by lane (NaN is ignored: it
    /// persists to the end, where the lanes are checked finite).
    #[inline(always)]
    pub(super) fn max_abs(self, values: &[Self]) -> Self {
        let mut out = self.0;
        for v in values {
            for (m, x) in out.iter_mut().zip(v.0) {
                *m = m.max(x.abs());
            }
        }
        Self(out)
    }
}

/// `a op b` lane by lane, for the four arithmetic operators.
macro_rules! lane_operator {
    ($($trait:ident $method:ident $assign:tt),*) => {$(
        impl<const L: usize> $trait for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                let mut out = self.0;
                for (x, y) in out.iter_mut().zip(rhs.0) {
                    *x $assign y;
                }
                Self(out)
            }
        }
    )*};
}

lane_operator!(Add add +=, Sub sub -=, Mul mul *=, Div div /=);

/// `h * k` lane by lane, `h` shared.
impl<const L: usize> Mul<Lanes<L>> for f64 {
    type Output = Lanes<L>;
    #[inline(always)]
    fn mul(self, rhs: Lanes<L>) -> Lanes<L> {
        let mut out = rhs.0;
        for x in &mut out {
            *x *= self;
        }
        Lanes(out)
    }
}
