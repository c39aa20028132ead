//! Fuzzing the case and MSH readers in-process: the seed files of `tests/fuzz/corpus/` are
//! mutated (byte flips, numbers replaced by nan/inf/huge/negative/zero, lines deleted,
//! duplicated or swapped, control characters inserted, truncation) with a fixed seed and fed
//! to `case::load_str` and `mesh::gmsh::read_msh_bytes` (and `quality::check` on the meshes
//! read). Every input must give a value or an error of one line: no panic (caught or not), no
//! input taking more than `PER_INPUT` to read.
//!
//! CI runs `FDEMTM_FUZZ_N` (default 300) mutations; `scripts/fuzz` runs 10,000 or more. An
//! input that fails is written to the temporary folder and named in the failure.

use fdemtm::guard::catch_quietly;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Longest a single input may take to read (the reader must never hang).
const PER_INPUT: Duration = Duration::from_secs(20);

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz/corpus")
}

/// xorshift64*: small, deterministic, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const NUMBERS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-300",
    "0",
    "-0",
    "-1",
    "1000000000000",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775808",
    "4294967296",
    "2147483648",
    "0.5",
    "[1.0, 2.0, 3.0]",
    "\"x\"",
];

/// Byte ranges of the numbers in `b` (a digit, maybe signed, and what follows it).
fn numbers(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        let after_word = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if starts && !after_word {
            let j = i
                + 1
                + b[i + 1..]
                    .iter()
                    .take_while(|c| c.is_ascii_digit() || b".eE+-".contains(c))
                    .count();
            out.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn lines(b: &[u8]) -> Vec<&[u8]> {
    b.split_inclusive(|&c| c == b'\n').collect()
}

/// One to three mutations of `seed`.
fn mutate(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..1 + rng.below(3) {
        if b.is_empty() {
            break;
        }
        match rng.below(8) {
            0 => {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
            1 => {
                let i = rng.below(b.len());
                b[i] = rng.next() as u8;
            }
            2 | 3 => {
                let nums = numbers(&b);
                if nums.is_empty() {
                    continue;
                }
                let (s, e) = nums[rng.below(nums.len())];
                let with = NUMBERS[rng.below(NUMBERS.len())].as_bytes();
                b.splice(s..e, with.iter().copied());
            }
            4 => {
                let ls = lines(&b);
                let k = rng.below(ls.len());
                b = ls
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| i != k)
                    .flat_map(|(_, l)| l.iter().copied())
                    .collect();
            }
            5 => {
                let ls = lines(&b);
                let k = rng.below(ls.len());
                let mut v: Vec<&[u8]> = ls.clone();
                v.insert(k, ls[k]);
                b = v.concat();
            }
            6 => {
                let ls = lines(&b);
                let mut v: Vec<&[u8]> = ls.clone();
                let (i, j) = (rng.below(ls.len()), rng.below(ls.len()));
                v.swap(i, j);
                b = v.concat();
            }
            _ => {
                if rng.below(2) == 0 {
                    b.truncate(rng.below(b.len()));
                } else {
                    let c = [b'\n', b'\r', b'\t', 0, 0x1b, b'"', b'[', b'$'][rng.below(8)];
                    b.insert(rng.below(b.len() + 1), c);
                }
            }
        }
    }
    b
}

/// What reading an input gave: `Ok(None)` accepted, `Ok(Some(msg))` refused with `msg`,
/// `Err(panic)` panicked.
fn read_case(bytes: &[u8], path: &Path) -> Result<Option<String>, String> {
    let text = String::from_utf8_lossy(bytes).into_owned();
    catch_quietly(|| match fdemtm::case::load_str(&text, path) {
        Ok(_) => None,
        Err(e) => Some(e.to_string()),
    })
}

fn read_msh(bytes: &[u8]) -> Result<Option<String>, String> {
    catch_quietly(|| match fdemtm::mesh::gmsh::read_msh_bytes(bytes) {
        Ok(m) => fdemtm::mesh::quality::check(&m)
            .err()
            .map(|e| e.to_string()),
        Err(e) => Some(e),
    })
}

/// Reads `input` on its own thread; panics (naming a saved copy of the input) on a panic, an
/// error of more than one line, or more than `PER_INPUT`.
fn check(name: &str, input: Vec<u8>, n: usize) -> bool {
    let is_case = name.ends_with(".toml");
    let path = corpus().join(name);
    let (tx, rx) = mpsc::channel();
    let data = input.clone();
    std::thread::spawn(move || {
        let r = if is_case {
            read_case(&data, &path)
        } else {
            read_msh(&data)
        };
        let _ = tx.send(r);
    });
    let failure = match rx.recv_timeout(PER_INPUT) {
        Ok(Ok(None)) => return true,
        Ok(Ok(Some(msg))) if !msg.contains('\n') && !msg.trim().is_empty() => return false,
        Ok(Ok(Some(msg))) => format!("an error of more than one line: {msg:?}"),
        Ok(Err(panic)) => format!("a panic: {panic}"),
        Err(_) => format!("no answer within {PER_INPUT:?}"),
    };
    let saved = std::env::temp_dir().join(format!("fdemtm-fuzz-{n}-{name}"));
    std::fs::write(&saved, &input).unwrap();
    panic!(
        "mutation {n} of {name} gave {failure} (input saved as {})",
        saved.display()
    );
}

#[test]
fn mutated_case_and_msh_files_are_read_or_refused_in_one_line() {
    let n: usize = std::env::var("FDEMTM_FUZZ_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let seed: u64 = std::env::var("FDEMTM_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5eed_f00d);
    let mut seeds: Vec<(String, Vec<u8>)> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml" || x == "msh"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    seeds.sort();
    assert!(seeds.len() >= 8, "{} seeds", seeds.len());
    // every seed is accepted as it is
    for (name, bytes) in &seeds {
        assert!(check(name, bytes.clone(), 0), "seed {name} is refused");
    }
    let mut rng = Rng(seed | 1);
    let start = Instant::now();
    let (mut accepted, mut slowest) = (0, Duration::ZERO);
    for k in 1..=n {
        let (name, bytes) = &seeds[rng.below(seeds.len())];
        let input = mutate(bytes, &mut rng);
        let t = Instant::now();
        accepted += usize::from(check(name, input, k));
        slowest = slowest.max(t.elapsed());
    }
    eprintln!(
        "fuzz: {n} mutations (seed {seed}) of {} files in {:.1} s, {accepted} accepted, \
         slowest {:.3} s",
        seeds.len(),
        start.elapsed().as_secs_f64(),
        slowest.as_secs_f64()
    );
}
