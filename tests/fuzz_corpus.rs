//! The fuzz targets' bodies (`fuzz/bodies.rs`) on stable Rust: every file of `fuzz/corpus/*`
//! (the seeds and everything the fuzzers kept or found), then deterministic mutations of them
//! (bit flips, byte changes, truncations, insertions, splices). The same bodies run under
//! libFuzzer with `cargo +nightly fuzz run TARGET` (docs/measurements.md, "Robustness"). Panics fail the test.
//! `UMBRA_FUZZ_MUTATIONS` sets the mutations per target (default 3000).

include!("../fuzz/bodies.rs");

use std::path::Path;

use umbra::base::SplitMix64 as Rng;

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz").join("corpus").join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("entry").path())
        .collect();
    files.sort();
    let inputs: Vec<Vec<u8>> = files.iter().map(|p| std::fs::read(p).expect("corpus file")).collect();
    assert!(!inputs.is_empty(), "empty corpus {}", dir.display());
    inputs
}

/// Tokens worth splicing into text inputs (scene files, glTF JSON).
const TOKENS: &[&[u8]] = &[
    b"nan",
    b"inf",
    b"-inf",
    b"1e308",
    b"-1e308",
    b"0",
    b"-1",
    b"4294967296",
    b"1e-320",
    b"[]",
    b"[[",
    b"]]",
    b"\"",
    b"=",
    b"\n[search]\n",
    b"\n[truth]\n",
    b"\nr = 4294967295\n",
    b"\ns = 4294967295\n",
    b"\nm = 4294967295\n",
    b"\"count\": 4294967295",
    b"\"byteOffset\": 4294967295",
    b"\"mode\": 4",
    b"\"children\": [0]",
    b"{}",
    b",",
];

fn mutate(rng: &mut Rng, seeds: &[Vec<u8>]) -> Vec<u8> {
    let mut data = seeds[below(rng, seeds.len())].clone();
    for _ in 0..1 + below(rng, 4) {
        let len = data.len();
        match below(rng, 7) {
            0 if len > 0 => {
                let i = below(rng, len);
                data[i] ^= 1 << below(rng, 8);
            }
            1 if len > 0 => {
                let i = below(rng, len);
                data[i] = [0x00, 0xff, 0x7f, 0x80, b'9', b'-'][below(rng, 6)];
            }
            2 => data.truncate(below(rng, len + 1)),
            3 => {
                let i = below(rng, len + 1);
                let t = TOKENS[below(rng, TOKENS.len())];
                data.splice(i..i, t.iter().copied());
            }
            4 if len > 1 => {
                let (a, b) = (below(rng, len), below(rng, len));
                let (a, b) = (a.min(b), a.max(b));
                data.drain(a..b);
            }
            5 => {
                let other = &seeds[below(rng, seeds.len())];
                let (i, j) = (below(rng, len + 1), below(rng, other.len() + 1));
                data.truncate(i);
                data.extend_from_slice(&other[j..]);
            }
            _ if len > 0 => {
                // Overwrite a 4-byte field (sizes, offsets, counts) with an extreme value.
                let i = below(rng, len);
                let v: u32 = [0, 1, u32::MAX, 0x7fff_ffff, 0x10000][below(rng, 5)];
                for (k, b) in v.to_be_bytes().iter().enumerate() {
                    if let Some(x) = data.get_mut(i + k) {
                        *x = *b;
                    }
                }
            }
            _ => {}
        }
    }
    data
}

fn mutations() -> usize {
    std::env::var("UMBRA_FUZZ_MUTATIONS").ok().and_then(|s| s.parse().ok()).unwrap_or(3000)
}

fn replay(target: &str, body: fn(&[u8]), seed: u64) {
    let seeds = corpus(target);
    for s in &seeds {
        body(s);
    }
    let mut rng = Rng::new(seed);
    for _ in 0..mutations() {
        let input = mutate(&mut rng, &seeds);
        body(&input);
    }
}

#[test]
fn scene_parser_corpus_and_mutations() {
    replay("scene_parser", fuzz_bodies::scene_parser, 1);
}

#[test]
fn mask_loader_corpus_and_mutations() {
    replay("mask_loader", fuzz_bodies::mask_loader, 2);
}

#[test]
fn gltf_loader_corpus_and_mutations() {
    replay("gltf_loader", fuzz_bodies::gltf_loader, 3);
}

/// Uniform in 0..n, as a slice index.
fn below(rng: &mut Rng, n: usize) -> usize {
    rng.below(n as u64) as usize
}
