//! Seeded mutations of files, for the loaders' fuzz tests: bit flips, truncations, random
//! overwrites and insertions, a digit grown into a huge count, and JSON values replaced by
//! hostile ones.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

/// `src` with one random mutation (`src` must not be empty).
pub fn bytes(rng: &mut ChaCha8Rng, src: &[u8]) -> Vec<u8> {
    let mut b = src.to_vec();
    let at = rng.random_range(0..b.len());
    match rng.random_range(0..5) {
        0 => {
            for _ in 0..rng.random_range(1..=8) {
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
        }
        1 => b.truncate(at),
        2 => {
            let n = rng.random_range(1..=16usize).min(b.len() - at);
            b[at..at + n].iter_mut().for_each(|x| *x = rng.random());
        }
        3 => {
            let n = rng.random_range(1..=16);
            let junk: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            b.splice(at..at, junk);
        }
        _ => grow_a_digit(rng, &mut b),
    }
    b
}

/// Replaces one ASCII digit with a run of 9s: a shape, a length or a width in a header or in
/// JSON becomes huge.
fn grow_a_digit(rng: &mut ChaCha8Rng, b: &mut Vec<u8>) {
    let digits: Vec<usize> = (0..b.len()).filter(|&i| b[i].is_ascii_digit()).collect();
    if digits.is_empty() {
        return;
    }
    let i = digits[rng.random_range(0..digits.len())];
    let run = vec![b'9'; rng.random_range(2..=20)];
    b.splice(i..=i, run);
}

/// Values a hostile or corrupt file may hold where another was expected.
fn hostile(rng: &mut ChaCha8Rng) -> Value {
    let choices = [
        json!(0),
        json!(-1),
        json!(1),
        json!(3),
        json!(1u64 << 40),
        json!(u64::MAX),
        json!(1e300),
        json!(-1e300),
        json!(0.5),
        json!(""),
        json!("tanh"),
        json!("box"),
        json!(null),
        json!(true),
        json!([]),
        json!([0]),
        json!([1u64 << 40]),
        json!({}),
    ];
    choices[rng.random_range(0..choices.len())].clone()
}

/// `v` with one value (at any depth) replaced by a [`hostile`] one, or one object key removed.
pub fn json_value(rng: &mut ChaCha8Rng, v: &Value) -> Value {
    let mut out = v.clone();
    let mut count = 0;
    visit(&mut out, &mut |_| {
        count += 1;
        false
    });
    let target = rng.random_range(0..count);
    let delete = rng.random_bool(0.2);
    let replacement = hostile(rng);
    let key_pick = rng.random::<u32>() as usize;
    let mut k = 0;
    visit(&mut out, &mut |node| {
        k += 1;
        if k - 1 != target {
            return false;
        }
        match node {
            Value::Object(map) if delete && !map.is_empty() => {
                let key = map.keys().nth(key_pick % map.len()).cloned();
                map.remove(&key.unwrap_or_default());
            }
            _ => *node = replacement.clone(),
        }
        true
    });
    out
}

/// Calls `f` on every value of `v`, parents before children; `f` returns whether it changed
/// the value, whose children are then not visited.
fn visit(v: &mut Value, f: &mut impl FnMut(&mut Value) -> bool) {
    if f(v) {
        return;
    }
    match v {
        Value::Array(items) => items.iter_mut().for_each(|x| visit(x, f)),
        Value::Object(map) => map.values_mut().for_each(|x| visit(x, f)),
        _ => {}
    }
}
