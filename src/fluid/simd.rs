//! Run-time selection of AVX2 code for the hot row kernels.
//!
//! The crate is built for the baseline x86-64 target (SSE2), where the row
//! kernels vectorise two doubles wide. [`avx2_dispatch!`] wraps a kernel so
//! that the same source is also compiled with AVX2 enabled and chosen at run
//! time when the CPU has it. Only the vector width changes: Rust never
//! contracts or reorders floating-point operations, so both versions give
//! bit-identical results.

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
