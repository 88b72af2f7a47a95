//! The long fuzzing run (the harness of `tests/fuzz_harness`, on stable Rust):
//!
//!     cargo run --release --example fuzz -- --reader off --count 1000000 [--seed 1]
//!     cargo run --release --example fuzz -- --reader all --count 1000000
//!
//! `--kinds` also lists the commonest kinds of refusal.
//! Readers: off, obj, ply, ply-binary, checkpoint, problem-toml, problem-json, all.
//! Prints per reader the inputs run, accepted, refused, panics (caught), refusals over
//! several lines, and the slowest input's time; writes the first panicking and the slowest
//! input to `fuzz-<reader>-panic.bin` / `fuzz-<reader>-slowest.bin`. Exit 1 on a panic, a
//! multi-line refusal or an input slower than a second. An abort would end the process
//! before its line is printed.

#[path = "../tests/fuzz_harness/mod.rs"]
mod fuzz_harness;

use fuzz_harness::{run, Corpus, Reader};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let which = get("--reader").unwrap_or_else(|| "all".into());
    let count: u64 = get("--count").map_or(100_000, |c| c.parse().expect("--count N"));
    let seed: u64 = get("--seed").map_or(1, |c| c.parse().expect("--seed N"));
    let readers: Vec<Reader> = if which == "all" {
        Reader::ALL.to_vec()
    } else {
        match Reader::from_name(&which) {
            Some(r) => vec![r],
            None => {
                eprintln!("error: unknown reader {which}: off, obj, ply, ply-binary, checkpoint, problem-toml, problem-json or all");
                std::process::exit(2);
            }
        }
    };
    let corpus = Corpus::new();
    let mut failed = false;
    println!(
        "{:<13} {:>9} {:>9} {:>9} {:>7} {:>9} {:>12} {:>9}",
        "reader", "inputs", "accepted", "refused", "panics", "multiline", "slowest_ms", "total_s"
    );
    for r in readers {
        let rep = run(&corpus, r, count, seed);
        println!(
            "{:<13} {:>9} {:>9} {:>9} {:>7} {:>9} {:>12.3} {:>9.1}",
            r.name(),
            rep.count,
            rep.accepted,
            rep.refused,
            rep.panics,
            rep.multiline_errors,
            rep.slowest.as_secs_f64() * 1e3,
            rep.elapsed.as_secs_f64()
        );
        if args.iter().any(|a| a == "--kinds") {
            let mut k: Vec<(&String, &u64)> = rep.kinds.iter().collect();
            k.sort_by(|a, b| b.1.cmp(a.1));
            for (m, n) in k.iter().take(25) {
                println!("    {n:>8}  {m}");
            }
            println!("    ({} kinds of refusal)", k.len());
        }
        std::fs::write(format!("fuzz-{}-slowest.bin", r.name()), &rep.slowest_input).ok();
        if let Some((input, msg)) = &rep.first_panic {
            eprintln!("{}: first panic: {msg}", r.name());
            std::fs::write(format!("fuzz-{}-panic.bin", r.name()), input).ok();
        }
        if let Some((_, msg)) = &rep.first_multiline {
            eprintln!("{}: first multi-line refusal: {msg:?}", r.name());
        }
        failed |= rep.panics > 0 || rep.multiline_errors > 0 || rep.slowest.as_secs_f64() >= 1.0;
    }
    std::process::exit(i32::from(failed));
}
