//! The solver's trace: one line per candidate, continuation run or switch on stderr, when
//! the environment variable `FLEXOVESICLE_TRACE` is set (for studies of where a cold solve
//! spends its time; off by default and then free).

/// Prints a line of the solver's trace on stderr when `FLEXOVESICLE_TRACE` is set (the
/// candidates a cold solve tries, with their outcome and time).
pub(crate) fn trace(line: impl FnOnce() -> String) {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    if *ON.get_or_init(|| std::env::var_os("FLEXOVESICLE_TRACE").is_some()) {
        eprintln!("[trace] {}", line());
    }
}
