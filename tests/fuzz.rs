//! A short run of the fuzzer (`tests/fuzz_harness`) over every reader of hostile input:
//! OFF, OBJ, PLY (ASCII and binary), checkpoints, problem files (TOML and JSON). No input
//! may panic, take a second, or be refused with a message of more than one line; seeds
//! must be accepted and mutations refused at least sometimes (the harness reaches the
//! readers' checks). The long run is `cargo run --release --example fuzz`.

#[path = "fuzz_harness/mod.rs"]
mod fuzz_harness;

use fuzz_harness::{run, Corpus, Reader};

/// Inputs per reader: 7 readers in about 2 s in release (27 µs an input measured).
const COUNT: u64 = 10_000;

#[test]
fn readers_survive_mutated_and_random_input() {
    let corpus = Corpus::new();
    for reader in Reader::ALL {
        let r = run(&corpus, reader, COUNT, 18);
        let name = reader.name();
        assert_eq!(r.count, COUNT);
        if let Some((input, msg)) = &r.first_panic {
            panic!(
                "{name}: {} panics, first: {msg} on {:?}",
                r.panics,
                String::from_utf8_lossy(input)
            );
        }
        if let Some((input, msg)) = &r.first_multiline {
            panic!(
                "{name}: a refusal over several lines: {msg:?} on {:?}",
                String::from_utf8_lossy(input)
            );
        }
        assert!(
            r.slowest.as_secs_f64() < 1.0,
            "{name}: an input took {:?}",
            r.slowest
        );
        assert!(r.refused > COUNT / 10, "{name}: only {} refused", r.refused);
        eprintln!(
            "{name}: {} inputs, {} accepted, {} refused, slowest {:?}, {:?} in all",
            r.count, r.accepted, r.refused, r.slowest, r.elapsed
        );
    }
}

/// The seeds themselves are valid (so mutations start from files the readers accept).
#[test]
fn every_seed_is_accepted() {
    let corpus = Corpus::new();
    for reader in Reader::ALL {
        for seed in corpus.seed_inputs(reader) {
            if let Err(e) = corpus.read(reader, seed) {
                panic!("{}: seed refused: {e}", reader.name());
            }
        }
    }
}
