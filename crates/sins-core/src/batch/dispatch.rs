//! The run-time choice of instruction set ([`SimdPath`]) and the driver that hands a batch's rows
//! to a kernel block by block, in parallel, each block compiled for the path asked for.
use crate::error::{Result, SinsError};
use crate::run::SENSOR_PARAMETERS;
use nalgebra::Vector3;
use rayon::prelude::*;

/// The instruction set a batch kernel runs with, chosen at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdPath {
    /// AVX-512F: 8 runs per instruction.
    Avx512,
    /// AVX2 (with FMA, unused: fusing would change the rounding): 4 runs per instruction.
    Avx2,
    /// What the build target guarantees (SSE2 on x86-64): 2 runs per instruction.
    Baseline,
}

impl SimdPath {
    /// The widest path this processor supports.
    #[must_use]
    pub fn detected() -> Self {
        Self::supported()[0]
    }

    /// Every path this processor supports, widest first.
    #[must_use]
    pub fn supported() -> Vec<Self> {
        [Self::Avx512, Self::Avx2, Self::Baseline].into_iter().filter(|p| p.is_supported()).collect()
    }

    /// True when this processor can run the path.
    #[must_use]
    pub fn is_supported(self) -> bool {
        match self {
            Self::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"),
            #[cfg(not(target_arch = "x86_64"))]
            Self::Avx512 | Self::Avx2 => false,
        }
    }

    /// Runs per lane group: the lanes of one register.
    #[must_use]
    pub fn lanes(self) -> usize {
        match self {
            Self::Avx512 => 8,
            Self::Avx2 => 4,
            Self::Baseline => 2,
        }
    }

    /// Its name, as the benchmarks and `sins.simd_path()` print it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Avx512 => "avx512",
            Self::Avx2 => "avx2",
            Self::Baseline => "baseline",
        }
    }

    /// The error for a path this processor cannot run.
    fn check_supported(self) -> Result<()> {
        if self.is_supported() {
            Ok(())
        } else {
            Err(SinsError::Invalid {
                field: "simd path".into(),
                reason: format!("{} is not supported by this processor", self.name()),
            })
        }
    }
}

/// One block's rows of the four outputs (row-major, `3 T` numbers per row).
pub struct BatchOut<'a> {
    /// `dR`, m.
    pub dr: &'a mut [f64],
    /// `dV`, m/s.
    pub dv: &'a mut [f64],
    /// Angle errors (9), rad.
    pub dangles: &'a mut [f64],
    /// `phi`, rad.
    pub phi: &'a mut [f64],
}

impl BatchOut<'_> {
    /// Writes the four vectors of row `row` at output slot `slot` (of `slots` per row); false when
    /// one of them is not finite.
    #[inline]
    fn write_row(&mut self, row: usize, slots: usize, slot: usize, values: [Vector3<f64>; 4]) -> bool {
        let at = 3 * (row * slots + slot);
        for (out, v) in [&mut *self.dr, &mut *self.dv, &mut *self.dangles, &mut *self.phi].into_iter().zip(values) {
            out[at..at + 3].copy_from_slice(v.as_slice());
        }
        values.iter().all(|v| v.iter().all(|x| x.is_finite()))
    }

    /// Writes the `used` lanes of group `g` still `usable` at output `slot` (of `slots` per row),
    /// lane `l`'s four vectors `(dR, dV, angle errors, phi)` being `errors(l)`; a lane whose output
    /// is not finite is cleared in `usable`.
    #[inline(always)]
    pub(super) fn write_group<const L: usize>(
        &mut self,
        g: usize,
        used: usize,
        slots: usize,
        slot: usize,
        usable: &mut [bool; L],
        errors: impl Fn(usize) -> [Vector3<f64>; 4],
    ) {
        for (l, ok) in usable.iter_mut().enumerate().take(used) {
            if *ok {
                *ok = self.write_row(g * L + l, slots, slot, errors(l));
            }
        }
    }
}

/// Lane groups per block: a block of `LANE_GROUPS_PER_BLOCK L` rows steps through the shared
/// table a window of steps at a time, each group in turn (`lane_model.rs`), so that the window is
/// read from cache by every group (a table of thousands of steps, read once per group of `L` rows
/// from memory, cost more than the arithmetic).
pub(super) const LANE_GROUPS_PER_BLOCK: usize = 8;

/// A kernel that answers one block of at most `LANE_GROUPS_PER_BLOCK L` rows.
pub(super) trait BlockKernel: Sync {
    /// Rows `first ..` of the batch: their parameters, outputs and `computed` flags.
    fn answer_block<const L: usize>(
        &self,
        first: usize,
        params: &[f64],
        out: &mut BatchOut<'_>,
        computed: &mut [bool],
    ) -> Result<()>;
}

/// `kernel.answer_block::<L>` compiled once per [`SimdPath`], with `L` its lanes; the path asked
/// for.
fn answer_block_on<K: BlockKernel>(
    path: SimdPath,
    kernel: &K,
    first: usize,
    params: &[f64],
    out: &mut BatchOut<'_>,
    computed: &mut [bool],
) -> Result<()> {
    match path {
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx512 => {
            #[target_feature(enable = "avx512f")]
            fn avx512<K: BlockKernel>(k: &K, f: usize, p: &[f64], o: &mut BatchOut<'_>, c: &mut [bool]) -> Result<()> {
                k.answer_block::<8>(f, p, o, c)
            }
            // SAFETY: `answer_blocks` checked `SimdPath::is_supported`: this processor has AVX-512F.
            unsafe { avx512(kernel, first, params, out, computed) }
        }
        #[cfg(target_arch = "x86_64")]
        SimdPath::Avx2 => {
            #[target_feature(enable = "avx2,fma")]
            fn avx2<K: BlockKernel>(k: &K, f: usize, p: &[f64], o: &mut BatchOut<'_>, c: &mut [bool]) -> Result<()> {
                k.answer_block::<4>(f, p, o, c)
            }
            // SAFETY: `answer_blocks` checked `SimdPath::is_supported`: this processor has AVX2 and
            // FMA.
            unsafe { avx2(kernel, first, params, out, computed) }
        }
        _ => kernel.answer_block::<2>(first, params, out, computed),
    }
}

/// Runs `kernel` over blocks of `LANE_GROUPS_PER_BLOCK path.lanes()` rows in parallel; each block
/// gets its rows' parameters, outputs (rows of `width` numbers) and `computed` flags.
pub(super) fn answer_blocks<K: BlockKernel>(
    path: SimdPath,
    kernel: &K,
    width: usize,
    params: &[f64],
    out: BatchOut<'_>,
    computed: &mut [bool],
) -> Result<()> {
    path.check_supported()?;
    let rows = computed.len();
    if params.len() != rows * SENSOR_PARAMETERS
        || [&out.dr, &out.dv, &out.dangles, &out.phi].iter().any(|o| o.len() != rows * width)
    {
        return Err(SinsError::Invalid {
            field: "batch".into(),
            reason: format!("{rows} rows need {rows} x {SENSOR_PARAMETERS} parameters and {rows} x {width} outputs"),
        });
    }
    let (rows_per_block, BatchOut { dr, dv, dangles, phi }) = (LANE_GROUPS_PER_BLOCK * path.lanes(), out);
    let w = rows_per_block * width;
    (dr.par_chunks_mut(w), dv.par_chunks_mut(w), dangles.par_chunks_mut(w), phi.par_chunks_mut(w))
        .into_par_iter()
        .zip(params.par_chunks(rows_per_block * SENSOR_PARAMETERS).zip(computed.par_chunks_mut(rows_per_block)))
        .enumerate()
        .try_for_each(|(b, ((dr, dv, dangles, phi), (p, c)))| {
            answer_block_on(path, kernel, b * rows_per_block, p, &mut BatchOut { dr, dv, dangles, phi }, c)
        })
}

/// Rows `g L ..` of a block's `computed` from their groups' flags.
pub(super) fn mark_computed<const L: usize>(computed: &mut [bool], usable: &[[bool; L]; LANE_GROUPS_PER_BLOCK]) {
    for (c, u) in computed.chunks_mut(L).zip(usable) {
        c.copy_from_slice(&u[..c.len()]);
    }
}
