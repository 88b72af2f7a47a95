//! A seeded, structure-aware fuzzer for the readers of hostile input, on stable Rust
//! (cargo-fuzz needs a nightly toolchain). Shared by the short run in `tests/fuzz.rs` and
//! the long runner `examples/fuzz.rs`.
//!
//! Each input is a valid seed file of its reader (meshes of levels 0–1 in every format and
//! encoding, a checkpoint, problem files) with 1–4 mutations stacked, or random bytes:
//! a token replaced by a hostile one (huge, negative, non-finite, 2^64 − 1, empty, another
//! keyword), a token or line deleted, a line duplicated or swapped, a truncation, inserted
//! or flipped bytes, binary fields overwritten with extreme bit patterns, and, for JSON, a
//! random leaf of the parsed value replaced, a key removed, an array cut or doubled. Each
//! reader call runs under `catch_unwind` and is timed; an `Err` must be one line.

#![allow(dead_code)]

use flexovesicle::meshio::{format_mesh, format_ply_binary, parse_mesh_bytes, Format};
use flexovesicle::model::Params;
use flexovesicle::pipeline::{parse_checkpoint, Problem, ProblemFormat};
use flexovesicle::surface::{icosphere, refined_sphere, Mesh};
use serde_json::Value;
use std::time::{Duration, Instant};

/// xorshift64* (deterministic for a seed).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    pub fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// The readers fuzzed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reader {
    Off,
    Obj,
    PlyAscii,
    PlyBinary,
    Checkpoint,
    ProblemToml,
    ProblemJson,
}

impl Reader {
    pub const ALL: [Reader; 7] = [
        Reader::Off,
        Reader::Obj,
        Reader::PlyAscii,
        Reader::PlyBinary,
        Reader::Checkpoint,
        Reader::ProblemToml,
        Reader::ProblemJson,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Reader::Off => "off",
            Reader::Obj => "obj",
            Reader::PlyAscii => "ply",
            Reader::PlyBinary => "ply-binary",
            Reader::Checkpoint => "checkpoint",
            Reader::ProblemToml => "problem-toml",
            Reader::ProblemJson => "problem-json",
        }
    }

    pub fn from_name(s: &str) -> Option<Reader> {
        Reader::ALL.into_iter().find(|r| r.name() == s)
    }
}

/// Tokens put in place of a token of a text file.
const HOSTILE: &[&str] = &[
    "0",
    "1",
    "2",
    "3",
    "4",
    "-1",
    "-0",
    "1e12",
    "1000000000000",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967295",
    "2147483648",
    "65535",
    "1e300",
    "-1e300",
    "1e400",
    "1e-320",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "0.5",
    "",
    "x",
    "\u{0}",
    "é",
    "99999999999999999999999999999999",
    "3 0 1 2",
    "#",
];

/// Keywords of the formats, swapped in for a token.
const KEYWORDS: &[&str] = &[
    "OFF",
    "v",
    "f",
    "vn",
    "ply",
    "format",
    "ascii",
    "binary_little_endian",
    "binary_big_endian",
    "element",
    "vertex",
    "face",
    "property",
    "list",
    "uchar",
    "char",
    "int",
    "uint",
    "short",
    "float",
    "double",
    "vertex_indices",
    "end_header",
    "comment",
    "x",
    "y",
    "z",
    "null",
    "true",
    "[]",
    "{}",
    "[",
    "]",
    "{",
    "}",
    "\"",
    ",",
    ":",
    "=",
    "area",
    "volume",
    "field",
    "field_dir",
    "free",
    "[method]",
    "[method.newton]",
    "kind",
    "\"fem\"",
    "\"axisym\"",
    "level",
    "start",
    "\"sphere\"",
    "{ mesh = \"m.off\" }",
    "resume",
    "tolerance",
    "max_iterations",
    "\"format_version\"",
    "\"polish\"",
    "\"positions\"",
];

/// Seeds and the fixed inputs of the readers.
pub struct Corpus {
    off: Vec<Vec<u8>>,
    obj: Vec<Vec<u8>>,
    ply: Vec<Vec<u8>>,
    ply_binary: Vec<Vec<u8>>,
    checkpoint: Vec<Vec<u8>>,
    checkpoint_json: Value,
    toml: Vec<Vec<u8>>,
    json: Vec<Vec<u8>>,
    json_values: Vec<Value>,
    /// The run a checkpoint is checked against, and its mesh (level 1).
    params: Params,
    mesh: Mesh,
}

const CHECKPOINT: &str = include_str!("../data/checkpoint_main_level1.json");

impl Corpus {
    pub fn new() -> Corpus {
        let meshes: Vec<(Mesh, Vec<[f64; 3]>)> = vec![icosphere(0).unwrap(), icosphere(1).unwrap()];
        let text = |f: Format| -> Vec<Vec<u8>> {
            meshes
                .iter()
                .map(|(m, p)| format_mesh(m, p, f).into_bytes())
                .collect()
        };
        let mut obj = text(Format::Obj);
        // OBJ with texture/normal indices and negative (relative) indices
        let (m0, p0) = &meshes[0];
        let mut s = String::from("# slashes\n");
        for p in p0 {
            s.push_str(&format!("v {} {} {}\nvn 0 0 1\n", p[0], p[1], p[2]));
        }
        for f in m0.faces() {
            let n = p0.len() as i64;
            s.push_str(&format!(
                "f {}/1/1 {}//1 {}\n",
                f[0] + 1,
                f[1] + 1,
                f[2] as i64 - n
            ));
        }
        obj.push(s.into_bytes());
        let ply_binary = meshes
            .iter()
            .flat_map(|(m, p)| {
                [
                    format_ply_binary(m, p, false),
                    format_ply_binary(m, p, true),
                ]
            })
            .collect();
        let problems_toml = [
            "area = 1.2\nvolume = 0.8\nfield = -1.0\n",
            "area = 1.2\nvolume = 0.8\nfield = -1.0\n[method]\nkind = \"fem\"\nlevel = 3\nstart = \"axisym\"\n[method.newton]\ntolerance = 1e-9\nmax_iterations = 50\n",
            "area = 1.0\nfree = true\nfield_dir = [1.0, 0.0, 0.0]\n[method]\nkind = \"fem\"\nlevel = 2\nstart = { mesh = \"shape.off\" }\ncheckpoint = \"state.json\"\neigenvalues = 0\n",
            "area = 1.1\nvolume = 0.9\n[method]\nkind = \"axisym\"\ncontact = \"cap\"\nrtol = 1e-10\n",
            "area = 1.0\nvolume = 0.85\nfree = true\n[method]\nkind = \"axisym\"\nbranch = \"prolate\"\n",
        ];
        let toml: Vec<Vec<u8>> = problems_toml
            .iter()
            .map(|s| s.as_bytes().to_vec())
            .collect();
        let json_values: Vec<Value> = problems_toml
            .iter()
            .map(|s| {
                let p: Problem = toml::from_str(s).unwrap();
                serde_json::to_value(&p).unwrap()
            })
            .collect();
        let json = json_values
            .iter()
            .map(|v| serde_json::to_vec_pretty(v).unwrap())
            .collect();
        let checkpoint_json: Value = serde_json::from_str(CHECKPOINT).unwrap();
        let mut with_version = checkpoint_json.clone();
        with_version["format_version"] = Value::from(1);
        Corpus {
            off: text(Format::Off),
            obj,
            ply: text(Format::Ply),
            ply_binary,
            checkpoint: vec![
                CHECKPOINT.as_bytes().to_vec(),
                serde_json::to_vec(&with_version).unwrap(),
            ],
            checkpoint_json,
            toml,
            json,
            json_values,
            params: Params::new(
                1.2,
                Some(0.8),
                1.0,
                flexovesicle::model::Confinement::Confined,
            )
            .unwrap(),
            mesh: refined_sphere(1).unwrap().0,
        }
    }

    /// Runs `reader` on `bytes`: `Ok(())` accepted, `Err(message)` refused.
    pub fn read(&self, reader: Reader, bytes: &[u8]) -> Result<(), String> {
        let r = match reader {
            Reader::Off => parse_mesh_bytes(bytes, Format::Off, "fuzz.off").map(|_| ()),
            Reader::Obj => parse_mesh_bytes(bytes, Format::Obj, "fuzz.obj").map(|_| ()),
            Reader::PlyAscii | Reader::PlyBinary => {
                parse_mesh_bytes(bytes, Format::Ply, "fuzz.ply").map(|_| ())
            }
            Reader::Checkpoint => {
                parse_checkpoint(bytes, "fuzz.json", &self.params, 1, &self.mesh).map(|_| ())
            }
            Reader::ProblemToml => Problem::parse(bytes, ProblemFormat::Toml, "fuzz.toml")
                .and_then(|p| p.validate())
                .map(|_| ()),
            Reader::ProblemJson => Problem::parse(bytes, ProblemFormat::Json, "fuzz.json")
                .and_then(|p| p.validate())
                .map(|_| ()),
        };
        r.map_err(|e| e.to_string())
    }

    /// The valid files the mutations start from.
    pub fn seed_inputs(&self, reader: Reader) -> &[Vec<u8>] {
        self.seeds(reader)
    }

    fn seeds(&self, reader: Reader) -> &[Vec<u8>] {
        match reader {
            Reader::Off => &self.off,
            Reader::Obj => &self.obj,
            Reader::PlyAscii => &self.ply,
            Reader::PlyBinary => &self.ply_binary,
            Reader::Checkpoint => &self.checkpoint,
            Reader::ProblemToml => &self.toml,
            Reader::ProblemJson => &self.json,
        }
    }

    /// The `k`-th input of `reader` for the generator `rng`: one in 16 random bytes, the
    /// rest a mutated seed.
    pub fn input(&self, reader: Reader, rng: &mut Rng) -> Vec<u8> {
        if rng.below(16) == 0 {
            let n = rng.below(600);
            let mut b: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
            // random bytes behind a plausible magic
            if rng.below(2) == 0 {
                let magic: &[u8] = match reader {
                    Reader::Off => b"OFF\n",
                    Reader::Obj => b"v ",
                    Reader::PlyAscii => b"ply\nformat ascii 1.0\n",
                    Reader::PlyBinary => b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
                    Reader::Checkpoint | Reader::ProblemJson => b"{\"area\":",
                    Reader::ProblemToml => b"area = ",
                };
                b.splice(0..0, magic.iter().copied());
            }
            return b;
        }
        // JSON readers: half the inputs mutate the parsed value (then mostly no text
        // mutation, so that they reach the checks behind the parser)
        let value_seed = match reader {
            Reader::Checkpoint => Some(&self.checkpoint_json),
            Reader::ProblemJson => Some(rng.pick(&self.json_values)),
            _ => None,
        };
        let (mut bytes, structured) = match value_seed {
            Some(v0) if rng.below(2) == 0 => {
                let mut v = v0.clone();
                for _ in 0..1 + rng.below(3) {
                    mutate_value(&mut v, rng);
                }
                (serde_json::to_vec(&v).unwrap(), rng.below(4) != 0)
            }
            _ => (rng.pick(self.seeds(reader)).clone(), false),
        };
        let binary = reader == Reader::PlyBinary;
        let rounds = if structured { 0 } else { 1 + rng.below(4) };
        for _ in 0..rounds {
            if binary && rng.below(2) == 0 {
                mutate_binary(&mut bytes, rng);
            } else {
                mutate_text(&mut bytes, rng);
            }
        }
        bytes.truncate(1 << 20);
        bytes
    }
}

impl Default for Corpus {
    fn default() -> Self {
        Corpus::new()
    }
}

/// Token boundaries (start, end) of the whitespace-separated tokens of `b` (bytes; any
/// byte that is not ASCII whitespace belongs to a token).
fn tokens(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in b.iter().enumerate() {
        let ws = c.is_ascii_whitespace();
        match (ws, start) {
            (false, None) => start = Some(i),
            (true, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, b.len()));
    }
    out
}

/// Line boundaries (start, end including the line break) of `b`.
fn lines(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            out.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < b.len() {
        out.push((s, b.len()));
    }
    out
}

/// One structure-aware mutation of a text file (also used on binary PLY headers).
fn mutate_text(b: &mut Vec<u8>, rng: &mut Rng) {
    match rng.below(10) {
        0..=2 => {
            // a token replaced by a hostile value
            let t = tokens(b);
            if t.is_empty() {
                return;
            }
            let (s, e) = *rng.pick(&t);
            let rep = rng.pick(HOSTILE).as_bytes().to_vec();
            b.splice(s..e, rep);
        }
        3 => {
            // a token replaced by a keyword
            let t = tokens(b);
            if t.is_empty() {
                return;
            }
            let (s, e) = *rng.pick(&t);
            b.splice(s..e, rng.pick(KEYWORDS).as_bytes().iter().copied());
        }
        4 => {
            // a token deleted
            let t = tokens(b);
            if t.is_empty() {
                return;
            }
            let (s, e) = *rng.pick(&t);
            b.drain(s..e);
        }
        5 => {
            // a line deleted
            let l = lines(b);
            if l.is_empty() {
                return;
            }
            let (s, e) = *rng.pick(&l);
            b.drain(s..e);
        }
        6 => {
            // a run of lines duplicated
            let l = lines(b);
            if l.is_empty() {
                return;
            }
            let i = rng.below(l.len());
            let j = (i + 1 + rng.below(8)).min(l.len());
            let chunk = b[l[i].0..l[j - 1].1].to_vec();
            let at = l[j - 1].1;
            b.splice(at..at, chunk);
        }
        7 => {
            // two lines swapped
            let l = lines(b);
            if l.len() < 2 {
                return;
            }
            let (i, j) = (rng.below(l.len()), rng.below(l.len()));
            let (i, j) = (i.min(j), i.max(j));
            if i == j {
                return;
            }
            let (a, c) = (b[l[i].0..l[i].1].to_vec(), b[l[j].0..l[j].1].to_vec());
            b.splice(l[j].0..l[j].1, a);
            b.splice(l[i].0..l[i].1, c);
        }
        8 => {
            // truncated
            let n = rng.below(b.len() + 1);
            b.truncate(n);
        }
        _ => {
            // random bytes inserted
            let at = rng.below(b.len() + 1);
            let n = 1 + rng.below(8);
            let ins: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
            b.splice(at..at, ins);
        }
    }
}

/// One mutation of binary PLY data: fields overwritten with extreme patterns, bits
/// flipped, truncation, or a header mutation.
fn mutate_binary(b: &mut Vec<u8>, rng: &mut Rng) {
    let body = b
        .windows(11)
        .position(|w| w == b"end_header\n")
        .map_or(0, |k| k + 11);
    if body >= b.len() {
        mutate_text(b, rng);
        return;
    }
    let at = body + rng.below(b.len() - body);
    match rng.below(4) {
        0 => {
            let patterns: [[u8; 8]; 8] = [
                f64::NAN.to_le_bytes(),
                1e300f64.to_le_bytes(),
                f64::INFINITY.to_be_bytes(),
                (-1e300f64).to_be_bytes(),
                [0xff; 8],
                [0x7f, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff],
                [0; 8],
                [0x80, 0, 0, 0, 0, 0, 0, 0],
            ];
            let p = rng.pick(&patterns);
            let n = *rng.pick(&[1usize, 2, 4, 8]);
            for (x, &y) in b.iter_mut().skip(at).zip(&p[..n]) {
                *x = y;
            }
        }
        1 => b[at] ^= 1 << rng.below(8),
        2 => b.truncate(at),
        _ => {
            let mut head = b[..body].to_vec();
            mutate_text(&mut head, rng);
            b.splice(..body, head);
        }
    }
}

/// Paths to the leaves of a JSON value (object keys and array indices).
fn leaf_paths(v: &Value, path: &mut Vec<PathStep>, out: &mut Vec<Vec<PathStep>>) {
    match v {
        Value::Object(m) => {
            out.push(path.clone());
            for (k, x) in m {
                path.push(PathStep::Key(k.clone()));
                leaf_paths(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            out.push(path.clone());
            // a few elements of long arrays, to keep this cheap
            let n = a.len();
            for i in [0, 1, n / 2, n.saturating_sub(1)] {
                if i < n {
                    path.push(PathStep::Index(i));
                    leaf_paths(&a[i], path, out);
                    path.pop();
                }
            }
        }
        _ => out.push(path.clone()),
    }
}

#[derive(Clone)]
enum PathStep {
    Key(String),
    Index(usize),
}

fn at_path<'a>(v: &'a mut Value, path: &[PathStep]) -> &'a mut Value {
    let mut cur = v;
    for s in path {
        cur = match s {
            PathStep::Key(k) => &mut cur[k.as_str()],
            PathStep::Index(i) => &mut cur[*i],
        };
    }
    cur
}

/// One mutation of a JSON value: a node replaced by a hostile value, a key removed, an
/// array cut, doubled or emptied.
fn mutate_value(v: &mut Value, rng: &mut Rng) {
    let mut paths = Vec::new();
    leaf_paths(v, &mut Vec::new(), &mut paths);
    let path = rng.pick(&paths).clone();
    let node = at_path(v, &path);
    let hostile: [Value; 16] = [
        Value::Null,
        Value::from(0),
        Value::from(-1),
        Value::from(u64::MAX),
        Value::from(i64::MIN),
        Value::from(1e300),
        Value::from(-1e300),
        Value::from(1e-320),
        Value::from(0.5),
        Value::from(99999),
        Value::from(true),
        Value::from("x"),
        Value::Array(vec![]),
        Value::Object(Default::default()),
        Value::from(vec![1.0, 2.0, 3.0]),
        Value::from(vec![Value::from(5.0); 3]),
    ];
    match rng.below(4) {
        0 | 1 => *node = rng.pick(&hostile).clone(),
        2 => {
            if let Value::Object(m) = node {
                if !m.is_empty() {
                    let k = m.keys().nth(rng.below(m.len())).unwrap().clone();
                    m.remove(&k);
                }
            } else if let Value::Number(n) = node {
                let x = n.as_f64().unwrap_or(0.0);
                let scale = *rng.pick(&[-1.0, 5.0, 1e6, 1e-9, 2.0]);
                if let Some(y) = serde_json::Number::from_f64(x * scale) {
                    *node = Value::Number(y);
                }
            }
        }
        _ => {
            if let Value::Array(a) = node {
                match rng.below(3) {
                    0 => {
                        let n = rng.below(a.len() + 1);
                        a.truncate(n);
                    }
                    1 => {
                        let c = a.clone();
                        a.extend(c);
                    }
                    _ => a.clear(),
                }
            } else {
                *node = rng.pick(&hostile).clone();
            }
        }
    }
}

/// The outcome of a run.
#[derive(Debug, Default, Clone)]
pub struct Report {
    pub count: u64,
    pub accepted: u64,
    pub refused: u64,
    pub panics: u64,
    /// Refusals whose message runs over more than one line.
    pub multiline_errors: u64,
    /// The longest time of one input (the least of its first run and three re-runs).
    pub slowest: Duration,
    /// The slowest input and the first panicking one (with its message).
    pub slowest_input: Vec<u8>,
    pub first_panic: Option<(Vec<u8>, String)>,
    pub first_multiline: Option<(Vec<u8>, String)>,
    pub elapsed: Duration,
    /// Refusals by kind: the message with its path, digits and quoted tokens removed.
    pub kinds: std::collections::BTreeMap<String, u64>,
}

/// The kind of a refusal message (for the histogram).
fn kind(msg: &str) -> String {
    let mut out = String::new();
    let mut quoted = false;
    for c in msg.chars() {
        match c {
            '`' => {
                quoted = !quoted;
                out.push('`');
            }
            _ if quoted => {}
            '0'..='9' => {
                if !out.ends_with('#') {
                    out.push('#');
                }
            }
            _ => out.push(c),
        }
        if out.chars().count() >= 70 {
            break;
        }
    }
    out
}

/// Runs `count` inputs of `reader` from `seed`, catching panics.
pub fn run(corpus: &Corpus, reader: Reader, count: u64, seed: u64) -> Report {
    let mut rng = Rng::new(seed ^ ((reader as u64 + 1) * 0x1234_5678_9ABC));
    let mut rep = Report::default();
    let t0 = Instant::now();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    for _ in 0..count {
        let input = corpus.input(reader, &mut rng);
        let t = Instant::now();
        let r =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| corpus.read(reader, &input)));
        let dt = t.elapsed();
        rep.count += 1;
        match r {
            Ok(Ok(())) => rep.accepted += 1,
            Ok(Err(msg)) => {
                rep.refused += 1;
                *rep.kinds.entry(kind(&msg)).or_default() += 1;
                if msg.contains('\n') {
                    rep.multiline_errors += 1;
                    if rep.first_multiline.is_none() {
                        rep.first_multiline = Some((input.clone(), msg));
                    }
                }
            }
            Err(payload) => {
                rep.panics += 1;
                if rep.first_panic.is_none() {
                    let msg = payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    rep.first_panic = Some((input.clone(), msg));
                }
            }
        }
        if dt > rep.slowest {
            // re-timed: the least of three more runs, so that a preemption on a busy
            // machine is not taken for the reader's cost
            let again = (0..3)
                .map(|_| {
                    let t = Instant::now();
                    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        corpus.read(reader, &input)
                    }));
                    t.elapsed()
                })
                .min()
                .unwrap_or(dt);
            let dt = dt.min(again);
            if dt > rep.slowest {
                rep.slowest = dt;
                rep.slowest_input = input;
            }
        }
    }
    std::panic::set_hook(hook);
    rep.elapsed = t0.elapsed();
    rep
}
