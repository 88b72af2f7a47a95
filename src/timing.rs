//! Wall time and memory of the stages of a run, for the JSON of a solve (`timings`) and
//! the mesh-scaling study of the validation report.
//!
//! A [`scope`] collects the stages that code on the same thread reports with [`timed`]
//! while it runs; outside a scope [`timed`] only runs its closure. Stages nest: a stage
//! timed inside another is named `outer/inner`, and repeated stages of one name add up
//! (with their number of calls). The worker threads of a parallel assembly record
//! nothing themselves: the stage around the parallel call is timed on the caller's thread.
//!
//! Memory: the process's peak resident set (`VmHWM` of `/proc/self/status`, Linux only)
//! at the end of each stage — the peak since the process started, unless a measurement
//! program asks for peaks per stage ([`set_peaks_per_stage`]; the library never does).

use serde::Serialize;
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// One stage: its name, total wall time, number of calls and the peak resident set over
/// its calls.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stage {
    /// `outer/inner` for a stage inside another.
    pub stage: String,
    /// Wall time summed over the calls, in seconds.
    pub seconds: f64,
    /// Number of calls.
    pub calls: usize,
    /// Peak resident set (MiB) over the calls (see [`set_peaks_per_stage`]); None where it
    /// cannot be read, or when every call was shorter than a millisecond.
    pub peak_rss_mib: Option<f64>,
}

/// The stages of a run, in the order they first started.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Timings {
    stages: Vec<Stage>,
}

impl Timings {
    /// The stages.
    pub fn stages(&self) -> &[Stage] {
        &self.stages
    }

    /// The stage named `name`, if it ran.
    pub fn get(&self, name: &str) -> Option<&Stage> {
        self.stages.iter().find(|s| s.stage == name)
    }

    /// Adds `seconds` (one call) to the stage `name`.
    pub fn add(&mut self, name: &str, seconds: f64, peak_rss_mib: Option<f64>) {
        match self.stages.iter_mut().find(|s| s.stage == name) {
            Some(s) => {
                s.seconds += seconds;
                s.calls += 1;
                s.peak_rss_mib = max_opt(s.peak_rss_mib, peak_rss_mib);
            }
            None => self.stages.push(Stage {
                stage: name.to_string(),
                seconds,
                calls: 1,
                peak_rss_mib,
            }),
        }
    }

    /// Appends the stages of `other` (adding to stages of the same name).
    pub fn extend(&mut self, other: &Timings) {
        for s in &other.stages {
            match self.stages.iter_mut().find(|t| t.stage == s.stage) {
                Some(t) => {
                    t.seconds += s.seconds;
                    t.calls += s.calls;
                    t.peak_rss_mib = max_opt(t.peak_rss_mib, s.peak_rss_mib);
                }
                None => self.stages.push(s.clone()),
            }
        }
    }
}

/// The collector of the innermost [`scope`] on this thread and the stages running in it
/// (name, the largest peak resident set sampled while it runs).
struct Collector {
    timings: Timings,
    stack: Vec<(&'static str, Option<f64>)>,
}

impl Collector {
    /// Folds a sampled peak into every running stage.
    fn fold_peak(&mut self, peak: Option<f64>) {
        for (_, m) in &mut self.stack {
            *m = max_opt(*m, peak);
        }
    }
}

fn max_opt(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.max(y)),
        (x, None) => x,
        (None, y) => y,
    }
}

thread_local! {
    static COLLECTORS: RefCell<Vec<Collector>> = const { RefCell::new(Vec::new()) };
}

/// Calls shorter than this (seconds) do not sample the peak resident set (unless peaks
/// are per stage): their `peak_rss_mib` stays from longer calls, or None.
const MIN_SAMPLED_SECONDS: f64 = 1e-3;

/// Whether [`timed`] resets the peak resident set at the start of every stage (see
/// [`set_peaks_per_stage`]).
static PEAKS_PER_STAGE: AtomicBool = AtomicBool::new(false);

/// With `true`, every stage's `peak_rss_mib` is its own peak (the high-water mark is
/// reset when a stage starts, after folding the mark so far into the stages around it);
/// with `false` (the default) it is the process's peak up to the end of the stage. For
/// measurement programs: a reset also lowers what `getrusage` and `time -v` report.
pub fn set_peaks_per_stage(on: bool) {
    PEAKS_PER_STAGE.store(on, Ordering::Relaxed);
}

/// Runs `f`, collecting the stages it reports with [`timed`] on this thread.
pub fn scope<T>(f: impl FnOnce() -> T) -> (T, Timings) {
    COLLECTORS.with(|c| {
        c.borrow_mut().push(Collector {
            timings: Timings::default(),
            stack: Vec::new(),
        })
    });
    // Pops the collector when done, also if `f` unwinds.
    struct Pop;
    impl Drop for Pop {
        fn drop(&mut self) {
            COLLECTORS.with(|c| c.borrow_mut().pop());
        }
    }
    let _pop = Pop;
    let out = f();
    let t = COLLECTORS.with(|c| {
        c.borrow_mut()
            .last_mut()
            .map(|col| std::mem::take(&mut col.timings))
            .unwrap_or_default()
    });
    (out, t)
}

/// Runs `f` as the stage `name` of the innermost [`scope`] (if any).
pub fn timed<T>(name: &'static str, f: impl FnOnce() -> T) -> T {
    let per_stage = PEAKS_PER_STAGE.load(Ordering::Relaxed);
    // The stage is listed when it starts (so outer stages precede their inner ones).
    let active = COLLECTORS.with(|c| match c.borrow_mut().last_mut() {
        Some(col) => {
            if per_stage {
                col.fold_peak(peak_rss_mib());
                reset_peak();
            }
            col.stack.push((name, None));
            let full = stage_name(&col.stack);
            if col.timings.get(&full).is_none() {
                col.timings.stages.push(Stage {
                    stage: full,
                    seconds: 0.0,
                    calls: 0,
                    peak_rss_mib: None,
                });
            }
            true
        }
        None => false,
    });
    if !active {
        return f();
    }
    let t0 = Instant::now();
    let out = f();
    let dt = t0.elapsed().as_secs_f64();
    // Reading /proc costs tens of µs: skipped after calls shorter than a millisecond (an
    // energy evaluation of a small mesh), whose peak the enclosing stage samples anyway.
    let sampled = if per_stage || dt >= MIN_SAMPLED_SECONDS {
        peak_rss_mib()
    } else {
        None
    };
    COLLECTORS.with(|c| {
        if let Some(col) = c.borrow_mut().last_mut() {
            let full = stage_name(&col.stack);
            let (_, own) = col.stack.pop().expect("the stage pushed above");
            let peak = max_opt(own, sampled);
            col.fold_peak(peak);
            col.timings.add(&full, dt, peak);
        }
    });
    out
}

fn stage_name(stack: &[(&'static str, Option<f64>)]) -> String {
    let names: Vec<&str> = stack.iter().map(|(n, _)| *n).collect();
    names.join("/")
}

/// The process's peak resident set in MiB (`VmHWM`), where Linux reports it.
pub fn peak_rss_mib() -> Option<f64> {
    status_kib("VmHWM:").map(|k| k / 1024.0)
}

/// The process's current resident set in MiB (`VmRSS`), where Linux reports it.
pub fn rss_mib() -> Option<f64> {
    status_kib("VmRSS:").map(|k| k / 1024.0)
}

/// Resets the peak resident set to the current one (`echo 5 > /proc/self/clear_refs`);
/// false where that is not possible. Also lowers what `getrusage` and `time -v` report
/// as the process's maximum, so only measurement programs call it.
pub fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", b"5").is_ok()
}

fn status_kib(key: &str) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    line[key.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nested stages get `outer/inner` names, repeated stages add up, and nothing is
    /// recorded outside a scope.
    #[test]
    fn stages_nest_and_accumulate() {
        assert_eq!(timed("outside", || 3), 3);
        let (v, t) = scope(|| {
            timed("outer", || {
                for _ in 0..3 {
                    timed("inner", || std::hint::black_box(1 + 1));
                }
            });
            timed("outer", || ());
            7
        });
        assert_eq!(v, 7);
        let names: Vec<_> = t.stages().iter().map(|s| s.stage.as_str()).collect();
        assert_eq!(names, ["outer", "outer/inner"]);
        assert_eq!(t.get("outer/inner").unwrap().calls, 3);
        assert_eq!(t.get("outer").unwrap().calls, 2);
        assert!(t.get("outer").unwrap().seconds >= t.get("outer/inner").unwrap().seconds);
        // the scope is gone
        let (_, t2) = scope(|| ());
        assert!(t2.stages().is_empty());
    }

    /// Where /proc is readable, the peak resident set is at least the current one.
    #[test]
    fn peak_is_at_least_current() {
        if let (Some(p), Some(r)) = (peak_rss_mib(), rss_mib()) {
            assert!(p >= r * 0.999 && r > 0.0);
        }
    }
}
