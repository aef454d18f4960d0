//! What the workers of one parallel fluid step share: a spin barrier between
//! its phases and raw views of the arrays they split between them.
//!
//! One parallel step is a single `rayon::join`: each worker runs the sweeps
//! on its own band of rows and meets the other at a [`SpinBarrier`] where
//! they exchange the rows at the cut. That keeps one wake-up of the pool per
//! step instead of one per phase.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A reusable barrier for `n` threads that spins (then yields) instead of
/// sleeping: the phases it separates last tens of microseconds, far less
/// than a sleep and wake-up. Everything written before [`SpinBarrier::wait`]
/// by any thread is visible to all threads after it. A thread that panics
/// while holding a [`BarrierGuard`] poisons the barrier, and the others then
/// panic in `wait` instead of waiting for it for ever.
pub struct SpinBarrier {
    n: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
    poisoned: AtomicBool,
}

/// Poisons its barrier if dropped while its thread unwinds from a panic.
pub struct BarrierGuard<'a>(&'a SpinBarrier);

impl Drop for BarrierGuard<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.poisoned.store(true, Ordering::Release);
        }
    }
}

impl SpinBarrier {
    /// A barrier for `n >= 1` threads.
    pub fn new(n: usize) -> Self {
        assert!(n >= 1, "a barrier needs at least one thread");
        Self {
            n,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
        }
    }

    /// A guard for one participating thread: hold it while the thread works.
    pub fn guard(&self) -> BarrierGuard<'_> {
        BarrierGuard(self)
    }

    /// Block until all `n` threads have called `wait` in this round.
    pub fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            // Last to arrive: reset the count for the next round, then release.
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            assert!(
                !self.poisoned.load(Ordering::Acquire),
                "another thread of the parallel step panicked"
            );
            if spins < 1 << 16 {
                std::hint::spin_loop();
                spins += 1;
            } else {
                // Oversubscribed machine: let the late thread run.
                std::thread::yield_now();
            }
        }
    }
}

/// A mutable array handed to the workers of one parallel step as a raw
/// pointer, so that they can write disjoint parts of it (their own bands of
/// rows). Between two barriers every element is accessed by at most one
/// worker, or only read.
pub struct Shared<T> {
    ptr: *mut T,
    len: usize,
}

impl<T> Clone for Shared<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Shared<T> {}

// SAFETY: `Shared` is a pointer to memory that outlives the parallel step
// (the step borrows it mutably for its whole duration); access is confined
// to disjoint parts per worker by the callers of `slice`/`slice_mut`.
unsafe impl<T: Send> Send for Shared<T> {}
// SAFETY: as for `Send`.
unsafe impl<T: Send> Sync for Shared<T> {}

impl<T> Shared<T> {
    /// View `v` for the duration of a parallel step (the caller keeps `v`
    /// borrowed and untouched while the view is used).
    pub fn new(v: &mut [T]) -> Self {
        Self {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }

    /// Elements `start..start + len`, mutable.
    ///
    /// # Safety
    /// No other reference to any of these elements may be alive while the
    /// result is, and the array must still be borrowed by the step.
    #[inline(always)]
    pub unsafe fn slice_mut<'a>(self, start: usize, len: usize) -> &'a mut [T] {
        assert!(start + len <= self.len, "shared slice out of bounds");
        // SAFETY: in bounds (checked); exclusivity is the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), len) }
    }

    /// Elements `start..start + len`, shared.
    ///
    /// # Safety
    /// No mutable reference to any of these elements may be alive while the
    /// result is, and the array must still be borrowed by the step.
    #[inline(always)]
    pub unsafe fn slice<'a>(self, start: usize, len: usize) -> &'a [T] {
        assert!(start + len <= self.len, "shared slice out of bounds");
        // SAFETY: in bounds (checked); no writer is the caller's contract.
        unsafe { std::slice::from_raw_parts(self.ptr.add(start), len) }
    }

    /// The whole array, shared (same contract as [`Shared::slice`]).
    ///
    /// # Safety
    /// As for [`Shared::slice`], for every element.
    #[inline(always)]
    pub unsafe fn all<'a>(self) -> &'a [T] {
        // SAFETY: the caller's contract.
        unsafe { self.slice(0, self.len) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::with_timeout;

    /// A thread that panics with a guard poisons the barrier: the other
    /// panics in `wait` instead of hanging.
    #[test]
    fn a_panicking_thread_poisons_the_barrier() {
        with_timeout(60, || {
            let barrier = SpinBarrier::new(2);
            let results: Vec<bool> = std::thread::scope(|s| {
                let a = s.spawn(|| {
                    let _g = barrier.guard();
                    panic!("worker failed before the barrier");
                });
                let b = s.spawn(|| {
                    let _g = barrier.guard();
                    barrier.wait();
                });
                vec![a.join().is_err(), b.join().is_err()]
            });
            assert_eq!(results, [true, true]);
        });
    }

    /// Every round of the barrier sees every write of the round before it.
    #[test]
    fn barrier_orders_rounds() {
        with_timeout(60, || {
            let workers = 3;
            let rounds = 200;
            let barrier = SpinBarrier::new(workers);
            let mut cells = vec![0usize; workers];
            let shared = Shared::new(&mut cells);
            std::thread::scope(|s| {
                for t in 0..workers {
                    let barrier = &barrier;
                    s.spawn(move || {
                        for r in 0..rounds {
                            // SAFETY: each worker writes only its own cell between barriers.
                            unsafe { shared.slice_mut(t, 1)[0] = r + 1 };
                            barrier.wait();
                            // SAFETY: between these barriers every cell is only read.
                            let all = unsafe { shared.all() };
                            assert!(all.iter().all(|&c| c == r + 1), "round {r}: {all:?}");
                            barrier.wait();
                        }
                    });
                }
            });
            assert!(cells.iter().all(|&c| c == rounds));
        });
    }
}
