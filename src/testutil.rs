//! Helpers shared by the unit tests.

/// A tiny deterministic linear congruential generator for test data.
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [-amp, amp).
    pub fn sym_amp(&mut self, amp: f64) -> f64 {
        amp * (2.0 * self.next() - 1.0)
    }
}

/// Runs `f` on a thread of its own and returns its result, or panics if it
/// has not finished within `secs` seconds: a test whose threads deadlock
/// (a barrier never released, a pool waiting on itself) fails instead of
/// hanging the suite. A panic of `f` is passed on to the caller unchanged.
pub fn with_timeout<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    use std::sync::mpsc::{RecvTimeoutError, channel};
    let (done, finished) = channel();
    let handle = std::thread::spawn(move || {
        let out = f();
        // The receiver is gone only after a timeout, which has already failed the test.
        let _ = done.send(());
        out
    });
    match finished.recv_timeout(std::time::Duration::from_secs(secs)) {
        Ok(()) => handle.join().expect("finished without panicking"),
        Err(RecvTimeoutError::Disconnected) => match handle.join() {
            Ok(out) => out,
            Err(panic) => std::panic::resume_unwind(panic),
        },
        // The thread is left running (it may spin for good): the test process
        // ends when the suite does.
        Err(RecvTimeoutError::Timeout) => panic!("timed out after {secs} s: deadlock?"),
    }
}

#[cfg(test)]
mod tests {
    use super::with_timeout;

    #[test]
    #[should_panic(expected = "timed out after 1 s")]
    fn with_timeout_fails_a_hanging_body() {
        with_timeout(1, || {
            std::thread::sleep(std::time::Duration::from_secs(3600))
        });
    }

    #[test]
    #[should_panic(expected = "the body's own panic")]
    fn with_timeout_passes_a_panic_on() {
        with_timeout(60, || panic!("the body's own panic"));
    }

    #[test]
    fn with_timeout_returns_the_result() {
        assert_eq!(with_timeout(60, || 6 * 7), 42);
    }
}
