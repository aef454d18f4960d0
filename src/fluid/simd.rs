//! Run-time selection of AVX2 code for the hot row kernels.
//!
//! The crate is built for the baseline x86-64 target (SSE2), where the row
//! kernels vectorise two doubles wide. [`avx2_dispatch!`] wraps a kernel so
//! that the same source is also compiled with AVX2 enabled and chosen at run
//! time when the CPU has it. Only the vector width changes: Rust never
//! contracts or reorders floating-point operations, so both versions give
//! bit-identical results.

use realfft::num_complex::Complex64;

/// Defines `$vis fn $name(args)` that calls `$imp(args)` compiled with AVX2
/// when the CPU supports it, and the baseline build of `$imp` otherwise.
/// `$imp` should be `#[inline(always)]` so that it is compiled into each version.
macro_rules! avx2_dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) => $imp:path) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        #[inline]
        $vis fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                fn avx2($($arg: $ty),*) {
                    $imp($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            $imp($($arg),*)
        }
    };
}

pub(crate) use avx2_dispatch;

/// A complex row viewed as its `2 n` doubles `[re_0, im_0, re_1, im_1, ...]`,
/// so that real-coefficient passes become plain vertical f64 arithmetic.
#[inline(always)]
pub fn as_f64(s: &[Complex64]) -> &[f64] {
    // SAFETY: `Complex<f64>` is `#[repr(C)]` with fields `re, im: f64`: size 16,
    // alignment 8, no padding, so `n` of them are exactly `2 n` valid f64
    // values at the same address; the borrow is carried over unchanged.
    unsafe { std::slice::from_raw_parts(s.as_ptr().cast::<f64>(), 2 * s.len()) }
}

/// Mutable [`as_f64`].
#[inline(always)]
pub fn as_f64_mut(s: &mut [Complex64]) -> &mut [f64] {
    // SAFETY: as in `as_f64`; every f64 bit pattern is a valid component, and
    // the exclusive borrow of `s` is carried over to the result.
    unsafe { std::slice::from_raw_parts_mut(s.as_mut_ptr().cast::<f64>(), 2 * s.len()) }
}

/// `L` consecutive doubles of an interleaved complex row (`L` even: whole
/// complex numbers), for kernels written once and compiled to full-width
/// vectors: every operation is lane by lane except [`Lanes::swap`].
#[derive(Clone, Copy)]
pub struct Lanes<const L: usize>(pub [f64; L]);

impl<const L: usize> Lanes<L> {
    /// `s[i..i + L]`.
    #[inline(always)]
    pub fn load(s: &[f64], i: usize) -> Self {
        Self(s[i..i + L].try_into().expect("L values"))
    }

    /// A real per-wavenumber coefficient row `c` (one value per complex
    /// number) at the lanes of the complex offset `i`: `[c_{i/2}, c_{i/2}, c_{i/2+1}, ...]`.
    #[inline(always)]
    pub fn load_dup(c: &[f64], i: usize) -> Self {
        let c = &c[i / 2..i / 2 + L / 2];
        Self(std::array::from_fn(|j| c[j / 2]))
    }

    /// Store into `s[i..i + L]`.
    #[inline(always)]
    pub fn store(self, s: &mut [f64], i: usize) {
        s[i..i + L].copy_from_slice(&self.0);
    }

    /// Exchange the two halves of every complex number: `(re, im) -> (im, re)`.
    #[inline(always)]
    pub fn swap(self) -> Self {
        Self(std::array::from_fn(|j| self.0[j ^ 1]))
    }

    /// The complex product `d x` lane-wise, with `d` given as the planes
    /// `dr = [Re d, Re d]` and `di = [-Im d, Im d]`: `x dr + swap(x) di`,
    /// which rounds exactly like `Complex64` multiplication.
    #[inline(always)]
    pub fn cmul(self, dr: Self, di: Self) -> Self {
        self * dr + self.swap() * di
    }
}

macro_rules! lanes_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const L: usize> std::ops::$tr for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Self(std::array::from_fn(|j| self.0[j] $op o.0[j]))
            }
        }
        impl<const L: usize> std::ops::$tr<f64> for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: f64) -> Self {
                Self(std::array::from_fn(|j| self.0[j] $op o))
            }
        }
    };
}
lanes_op!(Add, add, +);
lanes_op!(Sub, sub, -);
lanes_op!(Mul, mul, *);

/// Marks the end of one block of a kernel written with [`Lanes`]: an empty
/// `asm!` (no instructions, no memory effects) that the loop vectoriser cannot
/// widen, so a block loop keeps the straight full-width vector code of its
/// body instead of being re-vectorised across blocks with gathers and
/// shuffles (which LLVM otherwise picks for some kernels).
#[inline(always)]
pub fn block_boundary() {
    // SAFETY: an empty instruction sequence that reads and writes nothing.
    unsafe { std::arch::asm!("", options(nomem, nostack, preserves_flags)) }
}

/// The planes `([Re d, Re d], [-Im d, Im d])` per complex factor `d`, for [`Lanes::cmul`].
pub fn complex_planes(d: &[Complex64]) -> (Vec<f64>, Vec<f64>) {
    let re = d.iter().flat_map(|d| [d.re, d.re]).collect();
    let im = d.iter().flat_map(|d| [-d.im, d.im]).collect();
    (re, im)
}
