//! π_D^(n) of eq. (5.1) for the very steps it weights, counted by sorting their window keys
//! instead of hashing them into maps.
//!
//! [`super::counts`] groups windows in hash maps: fast while the distinct windows fit in
//! cache, but as n grows nearly every window becomes distinct and each step costs a cache
//! miss per map. Here every step leaves a record (its context key, its (context, action) key
//! and its position in the log); the records are partitioned on the context key's top bits
//! (one counting-sort pass) and each partition, small enough for the cache, is sorted and its
//! runs counted: c(h) is the length of a context's run, c(h, a) of a pair's run inside it.
//! The time depends on the number of steps, not on how many distinct windows there are.
//!
//! The price is memory linear in the log (32 bytes a step while fitting, 8 after), and a π_D
//! that only answers for the steps it was fitted on; [`super::fit`] starts with the maps and
//! comes here when they outgrow the cache.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::counts::{CountsSummary, IdExtent, Smoothing, c_ln_c, ratio};
use super::window::for_each_key;
use crate::error::{Error, Result};
use crate::io::{Episodes, LogSet};
use crate::weights::BehaviorModel;

/// One step: its window's key, the low half of its (window, action) key, and its index in
/// the log (files in order, rows in order).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Record {
    context: u128,
    /// Two actions of one window collide here with probability about 2⁻⁶⁴.
    pair: u64,
    at: u64,
}

/// Records per partition the sort aims at: a few hundred kilobytes, inside a core's cache.
const PARTITION_RECORDS: usize = 8 << 10;

/// Bytes a step costs at the peak of a fit: its record, and its copy in a partition.
pub const PEAK_BYTES_PER_STEP: u64 = 2 * std::mem::size_of::<Record>() as u64;

/// Each file of a log, as its path and rows: which log a [`StepProbs`] was fitted on.
type Files = Vec<(PathBuf, u64)>;

/// The index of each file's first row in the log.
fn file_offsets(files: &Files) -> Vec<u64> {
    let mut next = 0;
    files
        .iter()
        .map(|(_, rows)| {
            let at = next;
            next += rows;
            at
        })
        .collect()
}

/// The mergeable state of the fitting pass: one record per step.
#[derive(Debug, Clone, Default)]
pub struct WindowRecords {
    n: usize,
    files: Files,
    offsets: Vec<u64>,
    /// One chunk per batch, so merging moves no records.
    chunks: Vec<Vec<Record>>,
    extent: IdExtent,
}

impl WindowRecords {
    /// Empty records for windows of `n` earlier steps of `log`.
    pub fn new(n: usize, log: &LogSet) -> Self {
        Self::for_files(
            n,
            log.files.iter().map(|f| (f.path.clone(), f.rows)).collect(),
        )
    }

    fn for_files(n: usize, files: Files) -> Self {
        WindowRecords {
            n,
            offsets: file_offsets(&files),
            files,
            ..Self::default()
        }
    }

    /// Records every step of `episodes` (states and actions decoded).
    ///
    /// # Errors
    /// Internal, when the columns were not decoded.
    pub fn add_episodes(&mut self, episodes: &Episodes<'_>) -> Result<()> {
        self.extent.observe(episodes);
        let first = self.offsets[episodes.steps.file] + episodes.steps.first_row;
        let mut records = Vec::with_capacity(episodes.steps.episode.len());
        for_each_key(episodes, self.n, |row, k| {
            records.push(Record {
                context: k.context,
                pair: k.pair as u64,
                at: first + row as u64,
            });
        })?;
        self.chunks.push(records);
        Ok(())
    }

    /// Folds in the records of other steps.
    pub fn merge(&mut self, mut other: WindowRecords) {
        self.chunks.append(&mut other.chunks);
        self.extent.merge(other.extent);
    }

    /// The ids seen.
    pub fn extent(&self) -> IdExtent {
        self.extent
    }

    /// Counts the windows and gives π_D(A_t | H_{t−n:t}) of every step of the log.
    ///
    /// # Errors
    /// Internal, when the records do not cover each of the log's rows once.
    pub fn finish(self, smoothing: Option<Smoothing>) -> Result<StepProbs> {
        let steps: usize = self.chunks.iter().map(Vec::len).sum();
        let rows: u64 = self.files.iter().map(|(_, rows)| rows).sum();
        if steps as u64 != rows {
            return Err(Error::Internal(format!(
                "{steps} window records for a log of {rows} rows"
            )));
        }
        let partitions = partition(self.chunks, steps);
        let probs: Vec<AtomicU64> = (0..steps).map(|_| AtomicU64::new(0)).collect();
        let tallies: Vec<Tally> = partitions
            .into_par_iter()
            .map(|mut part| count_runs(&mut part, smoothing, &probs))
            .collect();
        let total = tallies.iter().fold(Tally::default(), |a, b| a.plus(b));
        let probs: Vec<f64> = probs
            .into_iter()
            .map(|p| f64::from_bits(p.into_inner()))
            .collect();
        Ok(StepProbs {
            probs,
            offsets: self.offsets,
            files: self.files,
            summary: CountsSummary {
                n: self.n,
                steps: steps as u64,
                contexts: total.contexts,
                pairs: total.pairs,
                log_likelihood: total.pair_c_ln_c - total.context_c_ln_c,
                smoothing,
            },
            extent: self.extent,
        })
    }
}

/// Splits the `steps` records of `chunks` on the top bits of their context keys into
/// partitions of about [`PARTITION_RECORDS`] each (a counting sort on those bits).
fn partition(chunks: Vec<Vec<Record>>, steps: usize) -> Vec<Vec<Record>> {
    let bits = (steps / PARTITION_RECORDS).max(1).ilog2().min(16);
    let bucket = |r: &Record| (r.context >> 64 >> (64 - bits)) as usize;
    let mut sizes = vec![0usize; 1 << bits];
    for r in chunks.iter().flatten() {
        sizes[bucket(r)] += 1;
    }
    let mut parts: Vec<Vec<Record>> = sizes.iter().map(|&n| Vec::with_capacity(n)).collect();
    for chunk in chunks {
        for r in chunk {
            parts[bucket(&r)].push(r);
        }
    }
    parts
}

/// What one partition holds: distinct windows and pairs, and the two halves of the
/// log-likelihood Σ c(h,a) ln c(h,a) − Σ c(h) ln c(h).
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    contexts: usize,
    pairs: usize,
    pair_c_ln_c: f64,
    context_c_ln_c: f64,
}

impl Tally {
    fn plus(self, other: &Tally) -> Tally {
        Tally {
            contexts: self.contexts + other.contexts,
            pairs: self.pairs + other.pairs,
            pair_c_ln_c: self.pair_c_ln_c + other.pair_c_ln_c,
            context_c_ln_c: self.context_c_ln_c + other.context_c_ln_c,
        }
    }
}

/// Sorts one partition, counts its runs and stores π_D of each of its steps in `probs`.
fn count_runs(part: &mut [Record], smoothing: Option<Smoothing>, probs: &[AtomicU64]) -> Tally {
    part.sort_unstable_by_key(|r| (r.context, r.pair));
    let mut tally = Tally::default();
    for window in part.chunk_by(|a, b| a.context == b.context) {
        let context = window.len() as u64;
        tally.contexts += 1;
        tally.context_c_ln_c += c_ln_c(context);
        for pair in window.chunk_by(|a, b| a.pair == b.pair) {
            let count = pair.len() as u64;
            tally.pairs += 1;
            tally.pair_c_ln_c += c_ln_c(count);
            let p = ratio(smoothing, count, context).to_bits();
            for r in pair {
                probs[r.at as usize].store(p, Ordering::Relaxed);
            }
        }
    }
    tally
}

/// π_D^(n)(A_t | H_{t−n:t}) of each step of the log it was fitted on, from
/// [`WindowRecords::finish`].
#[derive(Debug, Clone)]
pub struct StepProbs {
    probs: Vec<f64>,
    offsets: Vec<u64>,
    files: Files,
    summary: CountsSummary,
    extent: IdExtent,
}

impl StepProbs {
    /// The fit's size and log-likelihood.
    pub fn summary(&self) -> CountsSummary {
        self.summary.clone()
    }

    /// The ids seen.
    pub fn extent(&self) -> IdExtent {
        self.extent
    }

    /// π_D of the `len` steps from row `first_row` of file `file`.
    fn slice(&self, file: usize, first_row: u64, len: usize) -> Option<&[f64]> {
        let first = usize::try_from(self.offsets.get(file)? + first_row).ok()?;
        self.probs.get(first..first.checked_add(len)?)
    }
}

impl BehaviorModel for StepProbs {
    fn probs(&self, episodes: &Episodes<'_>, log: &LogSet, out: &mut Vec<f64>) -> Result<()> {
        let same_log = log.files.len() == self.files.len()
            && log
                .files
                .iter()
                .zip(&self.files)
                .all(|(f, (path, rows))| f.path == *path && f.rows == *rows);
        if !same_log {
            return Err(Error::Internal(
                "a π_D fitted step by step weights only the log it was fitted on".into(),
            ));
        }
        let steps = &episodes.steps;
        let probs = self
            .slice(steps.file, steps.first_row, steps.episode.len())
            .ok_or_else(|| Error::Internal("steps beyond the log π_D was fitted on".into()))?;
        out.extend_from_slice(probs);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::ris::counts::HistoryCounts;
    use crate::ris::flat::Flat;

    /// The log's parts as files of one batch each, named by index.
    fn files(parts: &[Flat]) -> Files {
        parts
            .iter()
            .enumerate()
            .map(|(i, p)| (PathBuf::from(i.to_string()), p.len() as u64))
            .collect()
    }

    /// π_D of every step, by sorting, with the parts' records merged in the given order.
    fn sorted(parts: &[Flat], n: usize, order: &[usize]) -> (Vec<f64>, CountsSummary) {
        let mut all = WindowRecords::for_files(n, files(parts));
        for &i in order {
            let mut r = WindowRecords::for_files(n, files(parts));
            r.add_episodes(&parts[i].episodes_at(i, 0)).unwrap();
            all.merge(r);
        }
        let fit = all.finish(None).unwrap();
        let mut probs = Vec::new();
        for (i, p) in parts.iter().enumerate() {
            probs.extend_from_slice(fit.slice(i, 0, p.len()).unwrap());
        }
        (probs, fit.summary())
    }

    /// The same by hash maps.
    fn hashed(parts: &[Flat], n: usize) -> (Vec<f64>, CountsSummary) {
        let mut c = HistoryCounts::new(n);
        for p in parts {
            c.add_episodes(&p.episodes()).unwrap();
        }
        let mut probs = Vec::new();
        for p in parts {
            c.probs(&p.episodes(), &mut probs).unwrap();
        }
        (probs, c.summary())
    }

    #[test]
    fn ris1_by_hand_across_files() {
        // As counts.rs's hand-worked log, split over two files.
        let parts = [
            Flat::new(&[(&[0, 1, 0], &[0, 1, 0])]),
            Flat::new(&[(&[0, 1], &[1, 1]), (&[0, 1, 0], &[0, 0, 1])]),
        ];
        let (a, b) = (2.0 / 3.0, 1.0 / 3.0);
        let (probs, summary) = sorted(&parts, 1, &[1, 0]);
        assert_eq!(probs, [a, 0.5, 1.0, b, 1.0, a, 0.5, 1.0]);
        // Windows: (s0) at t = 0; (s0 a0 s1), (s0 a1 s1), (s1 a1 s0), (s1 a0 s0).
        assert_eq!((summary.contexts, summary.pairs, summary.steps), (5, 7, 8));
        let ln_l: f64 = probs.iter().map(|p| p.ln()).sum();
        assert!((summary.log_likelihood - ln_l).abs() < 1e-12);
    }

    #[test]
    fn records_must_cover_the_log() {
        let part = Flat::new(&[(&[0, 1], &[1, 1])]);
        let mut r = WindowRecords::for_files(1, vec![(PathBuf::from("x"), 3)]);
        r.add_episodes(&part.episodes()).unwrap();
        assert!(r.finish(None).is_err());
    }

    #[test]
    fn partitions_split_on_the_top_bits_and_keep_every_record() {
        let records: Vec<Record> = (0..3 * PARTITION_RECORDS as u64)
            .map(|i| Record {
                context: u128::from(i.wrapping_mul(0x9E37_79B9_7F4A_7C15)) << 64,
                pair: 0,
                at: i,
            })
            .collect();
        let steps = records.len();
        let parts = partition(vec![records[..10].to_vec(), records[10..].to_vec()], steps);
        assert_eq!(parts.len(), 2);
        assert_eq!(parts.iter().map(Vec::len).sum::<usize>(), steps);
        for (b, part) in parts.iter().enumerate() {
            assert!(part.iter().all(|r| (r.context >> 127) as usize == b));
        }
    }

    proptest! {
        /// Sorting counts what the hash maps count, in any merge order.
        #[test]
        fn sorted_counts_equal_hashed_counts(
            episodes in proptest::collection::vec(
                proptest::collection::vec((0i64..3, 0i64..3), 1..8), 1..12),
            n in 0usize..5,
            split in 0usize..12,
        ) {
            let split_ep: Vec<(Vec<i64>, Vec<i64>)> = episodes
                .iter()
                .map(|ep| ep.iter().copied().unzip())
                .collect();
            let refs: Vec<(&[i64], &[i64])> =
                split_ep.iter().map(|(s, a)| (s.as_slice(), a.as_slice())).collect();
            let cut = split.min(refs.len() - 1) + 1;
            let mut parts = vec![Flat::new(&refs[..cut])];
            if cut < refs.len() {
                parts.push(Flat::new(&refs[cut..]));
            }
            let (want, want_summary) = hashed(&parts, n);
            let forward: Vec<usize> = (0..parts.len()).collect();
            let backward: Vec<usize> = forward.iter().rev().copied().collect();
            for order in [forward, backward] {
                let (got, summary) = sorted(&parts, n, &order);
                prop_assert_eq!(&got, &want);
                prop_assert_eq!(
                    (summary.contexts, summary.pairs, summary.steps),
                    (want_summary.contexts, want_summary.pairs, want_summary.steps)
                );
                prop_assert!((summary.log_likelihood - want_summary.log_likelihood).abs() < 1e-9);
            }
        }
    }
}
