//! The random stream of one bootstrap resample: four xoshiro256++ generators (Blackman &
//! Vigna, 2021) stepped in lockstep, their 64-bit outputs cut into 32-bit words, and the
//! multiply-shift that turns words into indices (Lemire, 2019; [`super::resample::draw`]).
//!
//! Resample k's four states are the first 128 bytes of the ChaCha8 stream `set_stream(k)`
//! of the seed, 32 bytes a lane, read as xoshiro256++ reads a seed (little-endian words).
//! ChaCha8 keys the resamples apart; xoshiro256++ makes the draws, which are most of the
//! bootstrap's time (m words a resample). The four lanes do not depend on each other, so
//! on x86-64 CPUs with AVX2 [`ResampleStream::products`] steps them as one 256-bit vector
//! and multiplies four words at a time. The words are the same on every CPU.
//!
//! No crate offers this: `rand_xoshiro` steps one generator, whose chain of dependent
//! operations bounds its speed, and the compiler does not vectorise four of them by
//! itself. The tests check every lane against `rand_xoshiro`, and the AVX2 path against
//! the portable one.

use std::convert::Infallible;
use std::ops::Range;

use rand::{Rng, SeedableRng, TryRng};
use rand_chacha::ChaCha8Rng;

/// Generators stepped together.
const LANES: usize = 4;

/// Words one step gives: every lane's low half, in lane order, then every high half.
pub const STEP_WORDS: usize = 2 * LANES;

/// Lanes of 64-bit words.
type Lanes = [u64; LANES];

/// A resample's random stream: the four states, word by word (`s[w][lane]`).
#[derive(Debug, Clone)]
pub struct ResampleStream {
    s: [Lanes; 4],
    /// The last step's words not yet handed out, `spare[used..]`.
    spare: [u32; STEP_WORDS],
    used: usize,
}

/// u·m split at bit 32: the index ⌊u·m / 2³²⌋ and the remainder u·m mod 2³² that decides
/// whether the word is rejected.
#[inline(always)]
pub fn split_product(u: u32, m: u32) -> (u32, u32) {
    let p = u64::from(u) * u64::from(m);
    ((p >> 32) as u32, p as u32)
}

impl ResampleStream {
    /// The stream of resample `k` under `seed`.
    pub fn new(seed: u64, k: u64) -> Self {
        let mut keyed = ChaCha8Rng::seed_from_u64(seed);
        keyed.set_stream(k);
        let seeds: [Lanes; LANES] = std::array::from_fn(|_| {
            let mut words = [0u64; 4];
            for w in &mut words {
                *w = keyed.next_u64();
            }
            // xoshiro's one forbidden state; ChaCha8 gives it with probability 2⁻²⁵⁶.
            if words == [0; 4] {
                words[0] = 1;
            }
            words
        });
        let s = std::array::from_fn(|w| std::array::from_fn(|lane| seeds[lane][w]));
        ResampleStream {
            s,
            spare: [0; STEP_WORDS],
            used: STEP_WORDS,
        }
    }

    /// Whether no word of an earlier step is left to hand out, as
    /// [`Self::products`] needs.
    #[inline]
    pub fn at_step(&self) -> bool {
        self.used == STEP_WORDS
    }

    /// Drops the words of the last step not yet handed out, so that the stream is
    /// [at a step](Self::at_step) again: after a few words for something else (a binomial
    /// draw), the indices that follow can take the [`Self::products`] path.
    #[inline]
    pub fn skip_to_step(&mut self) {
        self.used = STEP_WORDS;
    }

    /// The next `out.len()` words.
    pub fn fill(&mut self, out: &mut [u32]) {
        let lead = (STEP_WORDS - self.used).min(out.len());
        let (head, rest) = out.split_at_mut(lead);
        head.copy_from_slice(&self.spare[self.used..self.used + lead]);
        self.used += lead;
        let mut steps = rest.chunks_exact_mut(STEP_WORDS);
        for chunk in &mut steps {
            chunk.copy_from_slice(&step(&mut self.s));
        }
        let tail = steps.into_remainder();
        if !tail.is_empty() {
            self.spare = step(&mut self.s);
            tail.copy_from_slice(&self.spare[..tail.len()]);
            self.used = tail.len();
        }
    }

    /// The next `index.len()` words u, each as [`split_product`]`(u, m)` into `index` and
    /// `rest`, m = `range.len()`, with `range.start` added to every index (so indices on
    /// `range`): the same as [`Self::fill`] then mapping, without the words in between.
    /// Returns the smallest remainder.
    ///
    /// # Panics
    /// Unless the stream is [at a step](Self::at_step), `index` and `rest` are as long,
    /// and their length is a multiple of [`STEP_WORDS`].
    pub fn products(&mut self, range: Range<u32>, index: &mut [u32], rest: &mut [u32]) -> u32 {
        assert!(
            self.at_step() && index.len() == rest.len() && index.len().is_multiple_of(STEP_WORDS)
        );
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { avx2::products(&mut self.s, range, [index, rest]) };
        }
        products_portable(&mut self.s, range, [index, rest])
    }
}

/// The stream as a generator for `rand_distr`'s samplers: 32-bit words in order, a 64-bit
/// word from two of them (the first the low half).
impl TryRng for ResampleStream {
    type Error = Infallible;

    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        let mut w = [0];
        self.fill(&mut w);
        Ok(w[0])
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        let mut w = [0; 2];
        self.fill(&mut w);
        Ok(u64::from(w[0]) | (u64::from(w[1]) << 32))
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        rand::rand_core::utils::fill_bytes_via_next_word(dst, || self.try_next_u32())
    }
}

/// [`ResampleStream::products`] on any CPU.
/// `out` is `[index, rest]`.
fn products_portable(s: &mut [Lanes; 4], range: Range<u32>, out: [&mut [u32]; 2]) -> u32 {
    let [index, rest] = out;
    let (start, m) = (range.start, range.end - range.start);
    let mut low = u32::MAX;
    for (index, rest) in index
        .chunks_exact_mut(STEP_WORDS)
        .zip(rest.chunks_exact_mut(STEP_WORDS))
    {
        for ((j, r), u) in index.iter_mut().zip(rest).zip(step(s)) {
            let (q, p) = split_product(u, m);
            (*j, *r) = (start + q, p);
            low = low.min(p);
        }
    }
    low
}

/// One xoshiro256++ step of every lane, as words.
///
/// # Formula
/// Per lane: out = rotl(s₀ + s₃, 23) + s₀; t = s₁ ≪ 17; s₂ ^= s₀; s₃ ^= s₁; s₁ ^= s₂;
/// s₀ ^= s₃; s₂ ^= t; s₃ = rotl(s₃, 45).
#[inline]
fn step(s: &mut [Lanes; 4]) -> [u32; STEP_WORDS] {
    let [s0, s1, s2, s3] = s;
    let mut words = [0u32; STEP_WORDS];
    for i in 0..LANES {
        let r = s0[i]
            .wrapping_add(s3[i])
            .rotate_left(23)
            .wrapping_add(s0[i]);
        words[i] = r as u32;
        words[LANES + i] = (r >> 32) as u32;
        let t = s1[i] << 17;
        s2[i] ^= s0[i];
        s3[i] ^= s1[i];
        s1[i] ^= s2[i];
        s0[i] ^= s3[i];
        s2[i] ^= t;
        s3[i] = s3[i].rotate_left(45);
    }
    words
}

/// [`ResampleStream::products`] with AVX2: the four lanes of each state word in one
/// 256-bit register, the same formula as [`step`] and [`split_product`].
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::{
        __m256i, _mm256_add_epi32, _mm256_add_epi64, _mm256_blend_epi32, _mm256_loadu_si256,
        _mm256_min_epu32, _mm256_mul_epu32, _mm256_or_si256, _mm256_permutevar8x32_epi32,
        _mm256_set1_epi32, _mm256_set1_epi64x, _mm256_setr_epi32, _mm256_slli_epi64,
        _mm256_srli_epi64, _mm256_storeu_si256, _mm256_xor_si256,
    };

    use super::{Lanes, Range, STEP_WORDS};

    /// Loads one state word's lanes.
    #[target_feature(enable = "avx2")]
    fn load(v: &Lanes) -> __m256i {
        // SAFETY: 32 readable bytes; unaligned loads are allowed.
        unsafe { _mm256_loadu_si256(v.as_ptr().cast()) }
    }

    /// Stores 8 words.
    #[target_feature(enable = "avx2")]
    fn store(out: &mut [u32], v: __m256i) {
        assert_eq!(out.len(), STEP_WORDS);
        // SAFETY: 32 writable bytes, checked just above; unaligned stores are allowed.
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), v) }
    }

    /// Stores one state word's lanes.
    #[target_feature(enable = "avx2")]
    fn store_lanes(out: &mut Lanes, v: __m256i) {
        // SAFETY: 32 writable bytes; unaligned stores are allowed.
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), v) }
    }

    #[target_feature(enable = "avx2")]
    /// `out` is `[index, rest]`.
    pub(super) fn products(s: &mut [Lanes; 4], range: Range<u32>, out: [&mut [u32]; 2]) -> u32 {
        let [index, rest] = out;
        let (start, m) = (range.start, range.end - range.start);
        let [mut s0, mut s1, mut s2, mut s3] = [load(&s[0]), load(&s[1]), load(&s[2]), load(&s[3])];
        let mv = _mm256_set1_epi64x(i64::from(m));
        let offset = _mm256_set1_epi32(start as i32);
        // 32-bit halves [lo₀ hi₀ lo₁ hi₁ …] into [lo₀ lo₁ lo₂ lo₃ hi₀ hi₁ hi₂ hi₃].
        let order = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
        let mut low = _mm256_set1_epi32(-1);
        for (index, rest) in index
            .chunks_exact_mut(STEP_WORDS)
            .zip(rest.chunks_exact_mut(STEP_WORDS))
        {
            let sum = _mm256_add_epi64(s0, s3);
            let rotl23 =
                _mm256_or_si256(_mm256_slli_epi64::<23>(sum), _mm256_srli_epi64::<41>(sum));
            let r = _mm256_add_epi64(rotl23, s0);
            let t = _mm256_slli_epi64::<17>(s1);
            s2 = _mm256_xor_si256(s2, s0);
            s3 = _mm256_xor_si256(s3, s1);
            s1 = _mm256_xor_si256(s1, s2);
            s0 = _mm256_xor_si256(s0, s3);
            s2 = _mm256_xor_si256(s2, t);
            s3 = _mm256_or_si256(_mm256_slli_epi64::<45>(s3), _mm256_srli_epi64::<19>(s3));
            // Each lane's low word times m, and its high word times m, as 64-bit products.
            let lo = _mm256_mul_epu32(r, mv);
            let hi = _mm256_mul_epu32(_mm256_srli_epi64::<32>(r), mv);
            // Quotients: the high halves of both products; remainders: the low halves.
            let q = _mm256_blend_epi32::<0b1010_1010>(_mm256_srli_epi64::<32>(lo), hi);
            let rem = _mm256_blend_epi32::<0b1010_1010>(lo, _mm256_slli_epi64::<32>(hi));
            store(
                index,
                _mm256_add_epi32(_mm256_permutevar8x32_epi32(q, order), offset),
            );
            store(rest, _mm256_permutevar8x32_epi32(rem, order));
            low = _mm256_min_epu32(low, rem);
        }
        for (lanes, v) in s.iter_mut().zip([s0, s1, s2, s3]) {
            store_lanes(lanes, v);
        }
        let mut lows = [0u32; STEP_WORDS];
        store(&mut lows, low);
        lows.into_iter().fold(u32::MAX, u32::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn each_lane_is_xoshiro256plusplus_seeded_from_its_chacha8_bytes() {
        let (seed, k) = (11, 5);
        let mut keyed = ChaCha8Rng::seed_from_u64(seed);
        keyed.set_stream(k);
        let mut bytes = [0u8; 32 * LANES];
        keyed.fill_bytes(&mut bytes);
        let mut lanes: Vec<Xoshiro256PlusPlus> = bytes
            .chunks_exact(32)
            .map(|c| Xoshiro256PlusPlus::from_seed(c.try_into().unwrap()))
            .collect();
        let mut stream = ResampleStream::new(seed, k);
        let mut words = [0u32; 5 * STEP_WORDS];
        stream.fill(&mut words);
        for step in words.chunks_exact(STEP_WORDS) {
            for (i, lane) in lanes.iter_mut().enumerate() {
                let r = lane.next_u64();
                assert_eq!([step[i], step[LANES + i]], [r as u32, (r >> 32) as u32]);
            }
        }
    }

    #[test]
    fn products_equal_the_words_times_m_on_every_code_path() {
        for (start, m) in [
            (0, 1),
            (5, 7),
            (0, 100_000),
            (8192, 4096),
            ((1 << 30) - 1, 3 << 30),
            (0, u32::MAX),
        ] {
            let mut words = [0u32; 4 * STEP_WORDS];
            let mut by_words = ResampleStream::new(5, 8);
            by_words.fill(&mut words);
            let want: Vec<(u32, u32)> = words
                .iter()
                .map(|&u| {
                    let (q, r) = split_product(u, m);
                    (start + q, r)
                })
                .collect();
            // The dispatched path (AVX2 where this CPU has it), then the portable one, each
            // in two calls to check that the state carries over.
            let mut dispatched = ResampleStream::new(5, 8);
            let mut portable = ResampleStream::new(5, 8);
            let (mut index, mut rest) = ([0u32; 4 * STEP_WORDS], [0u32; 4 * STEP_WORDS]);
            let (mut pi, mut pr) = ([0u32; 4 * STEP_WORDS], [0u32; 4 * STEP_WORDS]);
            for half in [0..2 * STEP_WORDS, 2 * STEP_WORDS..4 * STEP_WORDS] {
                let low = dispatched.products(
                    start..start + m,
                    &mut index[half.clone()],
                    &mut rest[half.clone()],
                );
                let low_portable = products_portable(
                    &mut portable.s,
                    start..start + m,
                    [&mut pi[half.clone()], &mut pr[half.clone()]],
                );
                assert_eq!(low, *rest[half.clone()].iter().min().unwrap());
                assert_eq!(low_portable, low);
            }
            let got: Vec<(u32, u32)> = index.into_iter().zip(rest).collect();
            let got_portable: Vec<(u32, u32)> = pi.into_iter().zip(pr).collect();
            assert_eq!(got, want, "m = {m}");
            assert_eq!(got_portable, want, "m = {m}");
            assert_eq!(dispatched.s, by_words.s);
        }
    }

    #[test]
    fn words_do_not_depend_on_how_they_are_asked_for() {
        let mut whole = [0u32; 100];
        ResampleStream::new(3, 1).fill(&mut whole);
        let mut stream = ResampleStream::new(3, 1);
        let mut pieces = Vec::new();
        for len in [1, 7, 8, 0, 3, 16, 9, 56] {
            let mut part = vec![0u32; len];
            stream.fill(&mut part);
            pieces.extend(part);
        }
        assert_eq!(pieces, whole);
        assert_ne!(whole, {
            let mut other = [0u32; 100];
            ResampleStream::new(3, 2).fill(&mut other);
            other
        });
    }
}
