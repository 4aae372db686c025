//! The calling thread's CPU time: the clock of every benchmark, steadier than wall time on
//! a shared machine (time spent preempted by other processes is not counted).

/// Seconds of CPU time the calling thread has used, or `None` where the platform has no such
/// clock (off Unix) or the clock cannot be read.
pub fn thread_cpu_seconds() -> Option<f64> {
    thread_cpu_seconds_impl()
}

#[cfg(unix)]
fn thread_cpu_seconds_impl() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec that outlives the call, and
    // CLOCK_THREAD_CPUTIME_ID is a clock id every supported Unix defines; the call only
    // writes `ts`. (No safe std API reads a thread's CPU time; without it the timings on a
    // busy machine include time spent preempted, 10-80x the real cost measured here.)
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

#[cfg(not(unix))]
fn thread_cpu_seconds_impl() -> Option<f64> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn the_thread_clock_moves_forward_with_work() {
        let t0 = thread_cpu_seconds().expect("Unix has a thread CPU clock");
        let mut x = 0u64;
        for i in 0..2_000_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
        }
        std::hint::black_box(x);
        let t1 = thread_cpu_seconds().expect("the clock read once reads again");
        assert!(t1 > t0, "{t0} -> {t1}");
    }
}
