//! Byte-level mutations in the manner of AFL's havoc stage (Zalewski, "american fuzzy lop",
//! `afl-fuzz.c`: bit flips, interesting integers, block insertion, deletion and splicing),
//! plus one text-aware mutation: a run of decimal digits replaced by an interesting number,
//! which reaches the sizes written as text in `.npy` headers, JSON, OBJ and glTF.
//!
//! Every choice is drawn from one [`Rng`] stream, so a (seed, reader) pair always produces the
//! same sequence of inputs.

use rng::Rng;

/// Inputs never grow past this: the readers' interesting paths are in the first kilobytes, and
/// small inputs keep the executions fast.
pub const MAX_INPUT_BYTES: usize = 1 << 18;

/// Values that sit on the edges of integer types and of sizes (AFL's `INTERESTING_*` lists,
/// widened to 64 bits).
const INTERESTING: [u64; 20] = [
    0,
    1,
    2,
    3,
    4,
    0x7f,
    0x80,
    0xff,
    0x100,
    0x7fff,
    0xffff,
    0x1_0000,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    0x1_0000_0000,
    1 << 53,
    1_000_000_000_000_000_000,
    0x7fff_ffff_ffff_ffff,
    u64::MAX,
];

/// Decimal spellings of sizes and of the floats that readers must refuse.
const INTERESTING_TEXT: [&str; 22] = [
    "0",
    "1",
    "-1",
    "2",
    "7",
    "255",
    "65535",
    "65536",
    "2147483647",
    "2147483648",
    "4294967295",
    "4294967296",
    "1000000000000000000",
    "9223372036854775807",
    "18446744073709551615",
    "-9223372036854775808",
    "99999999999999999999999",
    "1e38",
    "1e308",
    "1e999",
    "-0",
    "0.5",
];

/// A uniform integer in `0..n` (`n > 0`; the modulo bias is irrelevant here).
pub fn below(rng: &mut Rng, n: usize) -> usize {
    debug_assert!(n > 0);
    if n <= u32::MAX as usize {
        rng.next_u32() as usize % n
    } else {
        ((u64::from(rng.next_u32()) << 32 | u64::from(rng.next_u32())) % n as u64) as usize
    }
}

/// One to four stacked mutations of `input`; `corpus` supplies the other half of a splice.
pub fn mutate(rng: &mut Rng, input: &[u8], corpus: &[Vec<u8>]) -> Vec<u8> {
    let mut out = input.to_vec();
    let rounds = 1 + below(rng, 4);
    for _ in 0..rounds {
        mutate_once(rng, &mut out, corpus);
    }
    out.truncate(MAX_INPUT_BYTES);
    out
}

fn mutate_once(rng: &mut Rng, data: &mut Vec<u8>, corpus: &[Vec<u8>]) {
    match below(rng, 10) {
        0 => flip_bits(rng, data),
        1 => random_byte(rng, data),
        2 => insert_bytes(rng, data),
        3 => delete_bytes(rng, data),
        4 => truncate(rng, data),
        5 => splice(rng, data, corpus),
        6 => interesting_integer(rng, data),
        7 | 8 => interesting_number_text(rng, data),
        _ => duplicate_block(rng, data),
    }
}

fn flip_bits(rng: &mut Rng, data: &mut [u8]) {
    if data.is_empty() {
        return;
    }
    for _ in 0..1 + below(rng, 4) {
        let bit = below(rng, data.len() * 8);
        data[bit / 8] ^= 1 << (bit % 8);
    }
}

fn random_byte(rng: &mut Rng, data: &mut [u8]) {
    if !data.is_empty() {
        let at = below(rng, data.len());
        data[at] = rng.next_u32() as u8;
    }
}

fn insert_bytes(rng: &mut Rng, data: &mut Vec<u8>) {
    let at = below(rng, data.len() + 1);
    let n = 1 + below(rng, 16);
    // Either random bytes or one repeated byte (a run of spaces, digits, 0xff).
    let fill: Vec<u8> =
        if below(rng, 2) == 0 { (0..n).map(|_| rng.next_u32() as u8).collect() } else { vec![rng.next_u32() as u8; n] };
    data.splice(at..at, fill);
}

fn delete_bytes(rng: &mut Rng, data: &mut Vec<u8>) {
    if data.is_empty() {
        return;
    }
    let at = below(rng, data.len());
    let n = (1 + below(rng, 16)).min(data.len() - at);
    data.drain(at..at + n);
}

fn truncate(rng: &mut Rng, data: &mut Vec<u8>) {
    let keep = below(rng, data.len() + 1);
    data.truncate(keep);
}

/// A prefix of this input followed by a suffix of another.
fn splice(rng: &mut Rng, data: &mut Vec<u8>, corpus: &[Vec<u8>]) {
    if corpus.is_empty() {
        return;
    }
    let other = &corpus[below(rng, corpus.len())];
    let cut = below(rng, data.len() + 1);
    let from = below(rng, other.len() + 1);
    data.truncate(cut);
    data.extend_from_slice(&other[from..]);
}

/// An interesting value written over 1, 2, 4 or 8 bytes, little- or big-endian (header
/// lengths, chunk sizes, image dimensions).
fn interesting_integer(rng: &mut Rng, data: &mut [u8]) {
    let width = [1, 2, 4, 8][below(rng, 4)];
    if data.len() < width {
        return;
    }
    let at = below(rng, data.len() - width + 1);
    let value = INTERESTING[below(rng, INTERESTING.len())];
    let bytes = if below(rng, 2) == 0 { value.to_le_bytes() } else { value.to_be_bytes() };
    let bytes = if below(rng, 2) == 0 { &bytes[..width] } else { &bytes[8 - width..] };
    data[at..at + width].copy_from_slice(bytes);
}

/// A run of ASCII digits (chosen among the first 64 runs) replaced by an interesting number.
fn interesting_number_text(rng: &mut Rng, data: &mut Vec<u8>) {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < data.len() && runs.len() < 64 {
        if data[i].is_ascii_digit() {
            let start = i;
            while i < data.len() && data[i].is_ascii_digit() {
                i += 1;
            }
            runs.push(start..i);
        } else {
            i += 1;
        }
    }
    if runs.is_empty() {
        return;
    }
    let run = runs.swap_remove(below(rng, runs.len()));
    let text = INTERESTING_TEXT[below(rng, INTERESTING_TEXT.len())];
    data.splice(run, text.bytes());
}

/// A block copied over or into another place (repeats JSON array items, OBJ lines, chunks).
fn duplicate_block(rng: &mut Rng, data: &mut Vec<u8>) {
    if data.is_empty() {
        return;
    }
    let from = below(rng, data.len());
    let n = (1 + below(rng, 64)).min(data.len() - from);
    let block = data[from..from + n].to_vec();
    let at = below(rng, data.len() + 1);
    data.splice(at..at, block);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_gives_the_same_inputs_and_another_seed_others() {
        let seed = b"{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }".to_vec();
        let corpus = vec![seed.clone(), b"PK\x03\x04abcdef".to_vec()];
        let run = |s: u64| {
            let mut rng = Rng::for_stream(s, 0);
            (0..200).map(|_| mutate(&mut rng, &seed, &corpus)).collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
        let inputs = run(7);
        assert!(inputs.iter().filter(|i| **i != seed).count() > 180, "almost every mutation changes the input");
    }

    #[test]
    fn number_text_mutation_rewrites_a_digit_run() {
        let mut rng = Rng::for_stream(1, 2);
        let mut seen_huge = false;
        for _ in 0..400 {
            let mut data = b"shape (3, 4)".to_vec();
            interesting_number_text(&mut rng, &mut data);
            let text = String::from_utf8(data).unwrap();
            assert!(text.starts_with("shape ("), "{text}");
            seen_huge |= text.contains("18446744073709551615");
        }
        assert!(seen_huge);
    }

    #[test]
    fn mutations_of_empty_inputs_do_not_panic_and_stay_bounded() {
        let mut rng = Rng::for_stream(3, 4);
        let big = vec![b'7'; MAX_INPUT_BYTES];
        for _ in 0..2000 {
            assert!(mutate(&mut rng, &[], &[]).len() <= 64 * 4);
            assert!(mutate(&mut rng, &big, std::slice::from_ref(&big)).len() <= MAX_INPUT_BYTES);
        }
    }
}
