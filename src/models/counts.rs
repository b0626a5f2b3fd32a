//! A counter of (u32, u32) keys: a dense table when the key space is small, a hash map with a
//! cheap multiplicative hash otherwise. The model's transition counts sit on the hot path of
//! DR / WDR / MB, where SipHash cost a quarter of the run time.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Key spaces up to this many cells are counted in a dense table.
const DENSE_LIMIT: usize = 1 << 20;

/// Counts of (row, column) keys.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyCounts {
    cols: usize,
    dense: Vec<u64>,
    sparse: HashMap<u64, u64, BuildHasherDefault<MulHasher>>,
}

impl KeyCounts {
    /// A counter for keys (row < `rows`, column < `cols`); `cols = 0` means unbounded columns.
    pub fn new(rows: usize, cols: usize) -> Self {
        let dense_cells = rows
            .checked_mul(cols)
            .filter(|&n| n > 0 && n <= DENSE_LIMIT);
        KeyCounts {
            cols: if dense_cells.is_some() { cols } else { 0 },
            dense: vec![0; dense_cells.unwrap_or(0)],
            sparse: HashMap::default(),
        }
    }

    /// Adds `n` to the count of (`row`, `col`).
    #[inline]
    pub fn add(&mut self, row: u32, col: u32, n: u64) {
        if self.cols > 0 {
            self.dense[row as usize * self.cols + col as usize] += n;
        } else {
            *self
                .sparse
                .entry((u64::from(row) << 32) | u64::from(col))
                .or_default() += n;
        }
    }

    /// Folds in `other` (built with the same shape).
    pub fn merge(&mut self, other: &KeyCounts) {
        for (a, b) in self.dense.iter_mut().zip(&other.dense) {
            *a += b;
        }
        for (k, v) in &other.sparse {
            *self.sparse.entry(*k).or_default() += v;
        }
    }

    /// The non-zero counts as ((row, col), count), sorted by key.
    pub fn sorted(&self) -> Vec<((u32, u32), u64)> {
        let mut out: Vec<((u32, u32), u64)> = if self.cols > 0 {
            self.dense
                .iter()
                .enumerate()
                .filter(|(_, n)| **n > 0)
                .map(|(i, n)| (((i / self.cols) as u32, (i % self.cols) as u32), *n))
                .collect()
        } else {
            self.sparse
                .iter()
                .map(|(k, n)| (((k >> 32) as u32, *k as u32), *n))
                .collect()
        };
        out.sort_unstable();
        out
    }
}

/// Fibonacci hashing of a u64 key (Knuth's multiplicative method): ample for integer keys
/// that come from the data, and far cheaper than SipHash.
#[derive(Debug, Default, Clone, Copy)]
pub struct MulHasher(u64);

impl Hasher for MulHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(b)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }

    fn write_u64(&mut self, n: u64) {
        self.0 = (self.0 ^ n).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_and_sparse_agree() {
        let mut d = KeyCounts::new(4, 5);
        let mut s = KeyCounts::new(4, 0);
        for (r, c) in [(0, 1), (3, 4), (0, 1), (2, 0)] {
            d.add(r, c, 1);
            s.add(r, c, 1);
        }
        let mut d2 = KeyCounts::new(4, 5);
        d2.add(3, 4, 5);
        d.merge(&d2);
        let mut s2 = KeyCounts::new(4, 0);
        s2.add(3, 4, 5);
        s.merge(&s2);
        let want = vec![((0, 1), 2), ((2, 0), 1), ((3, 4), 6)];
        assert_eq!(d.sorted(), want);
        assert_eq!(s.sorted(), want);
    }
}
