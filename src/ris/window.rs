//! History windows H_{t−n:t} = (S_{t−n}, A_{t−n}, …, S_{t−1}, A_{t−1}, S_t) of eq. (5.1) as
//! 128-bit keys, so that π_D^(n) can be counted by group-by over hashes instead of tuples.
//!
//! Each step becomes a fixed number of 64-bit words (a discrete id, or the bits of each
//! coordinate of a vector with −0.0 read as 0.0), states and actions interleaved, so the
//! window of step t is one contiguous slice of an episode's words and the context with its
//! action, (H_{t−n:t}, A_t), the same slice one action longer.
//!
//! - t ≥ n: the window holds exactly n earlier steps and is hashed as a slice (xxh3-128),
//!   so equal windows at different times are the same context, as π ∈ Πⁿ requires.
//! - t < n: the window is the whole prefix from step 0, "a context of its own". It is keyed
//!   by a chain (key_t = h(key_{t−1}, A_{t−1}, S_t), a different hash seed), which costs O(1)
//!   a step however long the prefix, so `ris:full` (n = L − 1) stays linear in L.
//!
//! Distinct windows collide with probability about k²/2¹²⁹ for k distinct windows.

use arrow_buffer::ToByteSlice;
use twox_hash::XxHash3_128;

use crate::error::{Error, Result};
use crate::io::{Episodes, ValuesRef};

/// Seed of the slice hash of full-length windows.
const SLICE_SEED: u64 = 0x5249_5345_0000_0001;
/// Seed of the prefix chain of windows shorter than n.
const CHAIN_SEED: u64 = 0x5249_5345_0000_0002;

/// The keys of one step: its context H_{t−n:t}, and the context with the action taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepKeys {
    /// Key of H_{t−n:t}.
    pub context: u128,
    /// Key of (H_{t−n:t}, A_t).
    pub pair: u128,
}

/// Words per step of a column.
fn width(values: &ValuesRef<'_>) -> usize {
    match values {
        ValuesRef::Discrete(_) => 1,
        ValuesRef::Vector { dim, .. } => *dim,
    }
}

/// Appends row `i` of `values` as words.
#[inline]
fn push_words(values: &ValuesRef<'_>, i: usize, out: &mut Vec<u64>) {
    match values {
        ValuesRef::Discrete(v) => out.push(v[i] as u64),
        // x + 0.0 turns −0.0 into 0.0 and leaves every other value as it is.
        ValuesRef::Vector { dim, data } => out.extend(
            data[i * dim..(i + 1) * dim]
                .iter()
                .map(|x| (x + 0.0).to_bits()),
        ),
    }
}

#[inline]
fn hash(seed: u64, words: &[u64]) -> u128 {
    XxHash3_128::oneshot_with_seed(seed, words.to_byte_slice())
}

/// The keys of a step with discrete `state` and `action` for windows of n = 0 earlier steps
/// (the same keys [`for_each_key`] gives such a step).
pub fn markov_keys(state: i64, action: i64) -> StepKeys {
    let words = [state as u64, action as u64];
    StepKeys {
        context: hash(SLICE_SEED, &words[..1]),
        pair: hash(SLICE_SEED, &words),
    }
}

/// Calls `f(row, keys)` for every step of `episodes`, in row order, with the keys of the
/// window of length `n` (states and actions must be decoded).
///
/// # Errors
/// An internal error when the state or action column was not decoded.
pub fn for_each_key(
    episodes: &Episodes<'_>,
    n: usize,
    mut f: impl FnMut(usize, StepKeys),
) -> Result<()> {
    let steps = &episodes.steps;
    let (Some(states), Some(actions)) = (steps.state, steps.action) else {
        return Err(Error::Internal(
            "state and action must be decoded for history keys".into(),
        ));
    };
    let (ds, da) = (width(&states), width(&actions));
    let w = ds + da;
    let mut words: Vec<u64> = Vec::new();
    let mut chain_buf: Vec<u64> = Vec::new();
    for rows in episodes.ranges() {
        words.clear();
        for i in rows.clone() {
            push_words(&states, i, &mut words);
            push_words(&actions, i, &mut words);
        }
        let mut prefix: u128 = 0;
        for (t, row) in rows.enumerate() {
            let state = &words[t * w..t * w + ds];
            let action = &words[t * w + ds..(t + 1) * w];
            let keys = if t < n {
                // key_t = h(key_{t−1}, A_{t−1}, S_t); key_0 = h(S_0).
                chain_buf.clear();
                if t > 0 {
                    chain_buf.extend([prefix as u64, (prefix >> 64) as u64]);
                    chain_buf.extend_from_slice(&words[(t - 1) * w + ds..t * w]);
                }
                chain_buf.extend_from_slice(state);
                prefix = hash(CHAIN_SEED, &chain_buf);
                chain_buf.clear();
                chain_buf.extend([prefix as u64, (prefix >> 64) as u64]);
                chain_buf.extend_from_slice(action);
                StepKeys {
                    context: prefix,
                    pair: hash(CHAIN_SEED, &chain_buf),
                }
            } else {
                let start = (t - n) * w;
                StepKeys {
                    context: hash(SLICE_SEED, &words[start..t * w + ds]),
                    pair: hash(SLICE_SEED, &words[start..(t + 1) * w]),
                }
            };
            f(row, keys);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::StepsView;

    fn view<'a>(states: &'a [i64], actions: &'a [i64], episode: &'a [i64]) -> StepsView<'a> {
        StepsView {
            file: 0,
            first_row: 0,
            episode,
            step: &[],
            reward: &[],
            state: Some(ValuesRef::Discrete(states)),
            action: Some(ValuesRef::Discrete(actions)),
            behavior_prob: None,
            eval_prob: None,
            terminal: None,
        }
    }

    fn keys(episodes: &Episodes<'_>, n: usize) -> Vec<StepKeys> {
        let mut out = Vec::new();
        for_each_key(episodes, n, |row, k| {
            assert_eq!(row, out.len());
            out.push(k);
        })
        .unwrap();
        out
    }

    #[test]
    fn equal_windows_share_a_key_and_short_windows_are_their_own() {
        // Episode 0: s 0 1 0 1, a 1 0 1 0. Episode 1: s 1 0 1, a 0 1 0.
        let states = [0, 1, 0, 1, 1, 0, 1];
        let actions = [1, 0, 1, 0, 0, 1, 0];
        let ep = [0, 0, 0, 0, 1, 1, 1];
        let episodes = Episodes {
            steps: view(&states, &actions, &ep),
            offsets: vec![0, 4, 7],
        };
        let k0 = keys(&episodes, 0);
        // n = 0: the context is the state alone.
        assert_eq!(k0[0].context, k0[2].context);
        assert_eq!(k0[1].context, k0[4].context);
        assert_ne!(k0[0].context, k0[1].context);
        assert_eq!(k0[0].pair, k0[2].pair);
        assert_ne!(k0[0].pair, k0[1].pair);
        assert_eq!(k0[1].pair, k0[4].pair); // (s 1, a 0) both times
        let k1 = keys(&episodes, 1);
        // n = 1: (s 0, a 1, s 1) at rows 1 and 3, and row 6 of episode 1's (s 0, a 1, s 1).
        assert_eq!(k1[1].context, k1[3].context);
        assert_eq!(k1[1].context, k1[6].context);
        // (s 1, a 0, s 0) at rows 2 and 5.
        assert_eq!(k1[2].context, k1[5].context);
        // Step 0 (s 0 alone, a prefix shorter than n) differs from the n = 0 key of s 0
        // and from every full window.
        assert_ne!(k1[0].context, k0[0].context);
        assert!(k1[1..4].iter().all(|k| k.context != k1[0].context));
        // The two episodes' first steps differ in state, so their prefixes differ.
        assert_ne!(k1[0].context, k1[4].context);
    }

    #[test]
    fn prefixes_chain_the_whole_history() {
        // n = 3 on two episodes that agree on s0 a0 s1 and differ in a1: the prefixes at
        // t = 2 differ, those at t = 0 and 1 agree.
        let states = [5, 6, 7, 5, 6, 7];
        let actions = [0, 1, 0, 0, 2, 0];
        let ep = [0, 0, 0, 1, 1, 1];
        let episodes = Episodes {
            steps: view(&states, &actions, &ep),
            offsets: vec![0, 3, 6],
        };
        let k = keys(&episodes, 3);
        assert_eq!(k[0], k[3]);
        assert_eq!(k[1].context, k[4].context);
        assert_ne!(k[1].pair, k[4].pair);
        assert_ne!(k[2].context, k[5].context);
    }

    #[test]
    fn vector_values_and_negative_zero() {
        let a = [0.0, 1.5, -0.0, 1.5];
        let ep = [0, 1];
        let episodes = Episodes {
            steps: StepsView {
                file: 0,
                first_row: 0,
                episode: &ep,
                step: &[],
                reward: &[],
                state: Some(ValuesRef::Vector {
                    dim: 1,
                    data: &[3.0, 3.0],
                }),
                action: Some(ValuesRef::Vector { dim: 2, data: &a }),
                behavior_prob: None,
                eval_prob: None,
                terminal: None,
            },
            offsets: vec![0, 1, 2],
        };
        let k = keys(&episodes, 0);
        assert_eq!(k[0], k[1]);
    }
}
