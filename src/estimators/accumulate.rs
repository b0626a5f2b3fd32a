//! Mergeable running sums shared by the estimators: a mean with its variance, and sums of
//! importance weights kept in log scale so that weights of any magnitude neither overflow nor
//! underflow.
//!
//! Every accumulator has `add`, `merge` and a finishing accessor, so the same code serves one
//! pass, row-group splits, threads and (later) partitions of a distributed engine.

/// Mean and variance of per-episode terms X_i by Welford's update and Chan et al.'s merge
/// (Chan, Golub & LeVeque 1983): n, mean x̄ and M2 = Σ (x_i − x̄)².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MeanVar {
    n: u64,
    mean: f64,
    m2: f64,
}

impl MeanVar {
    /// Adds one term.
    #[inline]
    pub fn add(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Folds in the terms of `other`.
    pub fn merge(&mut self, other: &MeanVar) {
        if other.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *other;
            return;
        }
        let n = self.n + other.n;
        let d = other.mean - self.mean;
        let w = other.n as f64 / n as f64;
        self.mean += d * w;
        self.m2 += other.m2 + d * d * self.n as f64 * w;
        self.n = n;
    }

    /// Number of terms.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// x̄, or `None` with no terms.
    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then_some(self.mean)
    }

    /// The standard error of x̄, sqrt(M2 / (n − 1) / n), or `None` with fewer than 2 terms.
    pub fn std_error(&self) -> Option<f64> {
        (self.n > 1).then(|| (self.m2 / (self.n - 1) as f64 / self.n as f64).sqrt())
    }
}

/// Σ w·x and Σ w, held as exp(shift)·(num, den) so that weights of any magnitude keep the
/// ratio Σ w·x / Σ w exact in scale. Weights arrive linear ([`WeightedSum::add`], one multiply)
/// or, where they left f64's comfortable range, as ln w ([`WeightedSum::add_log`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightedSum {
    shift: f64,
    inv_scale: f64,
    num: f64,
    den: f64,
}

/// A scaled weight above this is rescaled rather than summed, keeping headroom for sums.
const SCALED_MAX: f64 = 1e250;

impl Default for WeightedSum {
    fn default() -> Self {
        WeightedSum {
            shift: 0.0,
            inv_scale: 1.0,
            num: 0.0,
            den: 0.0,
        }
    }
}

impl WeightedSum {
    /// Adds w·x and w for a finite w ≥ 0.
    #[inline]
    pub fn add(&mut self, w: f64, x: f64) {
        let v = w * self.inv_scale;
        if v <= SCALED_MAX && (v >= f64::MIN_POSITIVE || w == 0.0) {
            self.num += v * x;
            self.den += v;
        } else {
            self.add_log(w.ln(), x);
        }
    }

    /// Adds w·x and w, with `log_w` = ln w (−∞ for w = 0 adds nothing).
    pub fn add_log(&mut self, log_w: f64, x: f64) {
        if log_w == f64::NEG_INFINITY {
            return;
        }
        if log_w > self.shift + 300.0 || self.den == 0.0 {
            self.rescale(log_w);
        }
        let w = (log_w - self.shift).exp();
        self.num += w * x;
        self.den += w;
    }

    fn rescale(&mut self, shift: f64) {
        if self.den > 0.0 {
            let scale = (self.shift - shift).exp();
            self.num *= scale;
            self.den *= scale;
        }
        self.shift = shift;
        self.inv_scale = (-shift).exp();
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &WeightedSum) {
        if other.den == 0.0 {
            return;
        }
        if self.den == 0.0 || other.shift > self.shift {
            let scale = if self.den == 0.0 {
                0.0
            } else {
                (self.shift - other.shift).exp()
            };
            self.num = self.num * scale + other.num;
            self.den = self.den * scale + other.den;
            self.shift = other.shift;
            self.inv_scale = other.inv_scale;
        } else {
            let scale = (other.shift - self.shift).exp();
            self.num += other.num * scale;
            self.den += other.den * scale;
        }
    }

    /// Σ w·x / Σ w, or `None` when every weight was zero.
    pub fn ratio(&self) -> Option<f64> {
        (self.den > 0.0).then(|| self.num / self.den)
    }

    /// Σ w expressed in units of exp(`shift`).
    fn den_at(&self, shift: f64) -> f64 {
        if self.den == 0.0 {
            0.0
        } else {
            self.den * (self.shift - shift).exp()
        }
    }
}

/// The per-decision weighted sum Σ_t Σ_i (ρ_t^i / Σ_j ρ_t^j) x_t^i of PDWIS and WDR
/// (Section 2.2.3.1 and 2.2.3.3), with the absorbing convention: an episode i that ends at
/// step T_i < t keeps its weight ρ_{T_i}^i in the normaliser of step t and adds x = 0.
///
/// Held per step t as a [`WeightedSum`] over the episodes still running at t, plus, per T,
/// the sum of the frozen weights of episodes that ended at T.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PerDecisionWeighted {
    running: Vec<WeightedSum>,
    ended: Vec<WeightedSum>,
}

impl PerDecisionWeighted {
    /// Adds one episode: `rho[t]` = ρ_t and `x[t]` for its steps t = 0..len; with
    /// `log_rho`, ρ_t is taken from ln ρ_t instead (for weights outside f64's safe range).
    #[inline]
    pub fn add_episode(
        &mut self,
        rho: &[f64],
        log_rho: Option<&[f64]>,
        x: impl Iterator<Item = f64>,
    ) {
        let len = rho.len();
        if len == 0 {
            return;
        }
        if self.running.len() < len {
            self.running.resize(len, WeightedSum::default());
            self.ended.resize(len, WeightedSum::default());
        }
        match log_rho {
            None => {
                for ((slot, &w), x) in self.running.iter_mut().zip(rho).zip(x) {
                    slot.add(w, x);
                }
                self.ended[len - 1].add(rho[len - 1], 0.0);
            }
            Some(log_rho) => {
                for ((slot, &lw), x) in self.running.iter_mut().zip(log_rho).zip(x) {
                    slot.add_log(lw, x);
                }
                self.ended[len - 1].add_log(log_rho[len - 1], 0.0);
            }
        }
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &PerDecisionWeighted) {
        if self.running.len() < other.running.len() {
            self.running
                .resize(other.running.len(), WeightedSum::default());
            self.ended.resize(other.ended.len(), WeightedSum::default());
        }
        for (a, b) in self.running.iter_mut().zip(&other.running) {
            a.merge(b);
        }
        for (a, b) in self.ended.iter_mut().zip(&other.ended) {
            a.merge(b);
        }
    }

    /// The sum over steps, or `None` when every weight at t = 0 was zero (or no episodes).
    pub fn finish(&self) -> Option<f64> {
        if self.running.first().is_none_or(|s| s.den == 0.0) {
            return None;
        }
        let mut frozen = WeightedSum::default();
        let mut total = 0.0;
        for (slot, ended) in self.running.iter().zip(&self.ended) {
            if slot.den > 0.0 {
                let den = slot.den + frozen.den_at(slot.shift);
                total += slot.num / den;
            }
            frozen.merge(ended);
        }
        Some(total)
    }
}

/// Effective sample size (Σ w)² / Σ w² and the largest weight of full-trajectory weights,
/// kept in log scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightSpread {
    shift: f64,
    s1: f64,
    s2: f64,
    max_log: f64,
    zeros: u64,
    n: u64,
}

impl Default for WeightSpread {
    fn default() -> Self {
        WeightSpread {
            shift: f64::NEG_INFINITY,
            s1: 0.0,
            s2: 0.0,
            max_log: f64::NEG_INFINITY,
            zeros: 0,
            n: 0,
        }
    }
}

impl WeightSpread {
    /// Adds one weight w, given as ln w.
    #[inline]
    pub fn add(&mut self, log_w: f64) {
        self.n += 1;
        if log_w == f64::NEG_INFINITY {
            self.zeros += 1;
            return;
        }
        self.max_log = self.max_log.max(log_w);
        if log_w > self.shift {
            let scale = (self.shift - log_w).exp();
            self.s1 *= scale;
            self.s2 *= scale * scale;
            self.shift = log_w;
        }
        let w = (log_w - self.shift).exp();
        self.s1 += w;
        self.s2 += w * w;
    }

    /// Folds in `other`.
    pub fn merge(&mut self, other: &WeightSpread) {
        self.n += other.n;
        self.zeros += other.zeros;
        self.max_log = self.max_log.max(other.max_log);
        if other.shift == f64::NEG_INFINITY {
            return;
        }
        let (hi, lo) = if other.shift > self.shift {
            (*other, *self)
        } else {
            (*self, *other)
        };
        let scale = (lo.shift - hi.shift).exp();
        self.s1 = hi.s1 + lo.s1 * scale;
        self.s2 = hi.s2 + lo.s2 * scale * scale;
        self.shift = hi.shift;
    }

    /// (Σ w)² / Σ w², or `None` when every weight was zero.
    pub fn effective_sample_size(&self) -> Option<f64> {
        (self.s2 > 0.0).then(|| self.s1 * self.s1 / self.s2)
    }

    /// The largest weight (may be +∞ if it exceeds f64's range).
    pub fn max_weight(&self) -> f64 {
        self.max_log.exp()
    }

    /// The largest weight's share of Σ w.
    pub fn max_share(&self) -> Option<f64> {
        (self.s1 > 0.0).then(|| (self.max_log - self.shift).exp() / self.s1)
    }

    /// Number of zero weights.
    pub fn zeros(&self) -> u64 {
        self.zeros
    }

    /// Number of weights.
    pub fn count(&self) -> u64 {
        self.n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_var_matches_two_pass_and_merges() {
        let xs = [1.0, 2.0, 4.0, 8.0, 16.0];
        let mut all = MeanVar::default();
        xs.iter().for_each(|&x| all.add(x));
        // mean 6.2; Σ(x − 6.2)² = 27.04 + 17.64 + 4.84 + 3.24 + 96.04 = 148.8;
        // s² = 37.2; se = sqrt(37.2 / 5).
        assert!((all.mean().unwrap() - 6.2).abs() < 1e-12);
        assert!((all.std_error().unwrap() - (37.2f64 / 5.0).sqrt()).abs() < 1e-12);
        let (mut a, mut b) = (MeanVar::default(), MeanVar::default());
        xs[..2].iter().for_each(|&x| a.add(x));
        xs[2..].iter().for_each(|&x| b.add(x));
        a.merge(&b);
        assert!((a.mean().unwrap() - 6.2).abs() < 1e-12);
        assert!((a.std_error().unwrap() - all.std_error().unwrap()).abs() < 1e-12);
    }

    #[test]
    fn weighted_sum_is_scale_free() {
        // w = [1, 3], x = [2, 4] -> (2 + 12) / 4 = 3.5, at any common scale.
        for scale in [0.0, 800.0, -800.0] {
            let mut s = WeightedSum::default();
            s.add_log(scale, 2.0);
            s.add_log(scale + 3f64.ln(), 4.0);
            assert!((s.ratio().unwrap() - 3.5).abs() < 1e-12, "scale {scale}");
            // The same weights arriving linear where they fit in f64.
            let mut lin = WeightedSum::default();
            lin.add(scale.exp(), 2.0);
            lin.add(3.0 * scale.exp(), 4.0);
            if scale.exp().is_normal() {
                assert!(
                    (lin.ratio().unwrap() - 3.5).abs() < 1e-12,
                    "linear, scale {scale}"
                );
            }
        }
        let mut z = WeightedSum::default();
        z.add_log(f64::NEG_INFINITY, 1.0);
        z.add(0.0, 1.0);
        assert_eq!(z.ratio(), None);
    }

    #[test]
    fn per_decision_weighted_freezes_ended_episodes() {
        // Episode 1: ρ = [1, 2], x = [1, 1]; episode 2: ρ = [1], x = [3] (ends at t = 0).
        // t = 0: (1·1 + 1·3) / 2 = 2; t = 1: (2·1 + 0) / (2 + 1) = 2/3.
        let mut p = PerDecisionWeighted::default();
        p.add_episode(&[1.0, 2.0], None, [1.0, 1.0].into_iter());
        p.add_episode(&[1.0], None, [3.0].into_iter());
        assert!((p.finish().unwrap() - (2.0 + 2.0 / 3.0)).abs() < 1e-12);
        // The same in log space.
        let mut q = PerDecisionWeighted::default();
        q.add_episode(&[1.0, 2.0], Some(&[0.0, 2f64.ln()]), [1.0, 1.0].into_iter());
        q.add_episode(&[1.0], Some(&[0.0]), [3.0].into_iter());
        assert!((q.finish().unwrap() - (2.0 + 2.0 / 3.0)).abs() < 1e-12);
    }

    #[test]
    fn spread_reports_ess() {
        // w = [1, 1, 2]: (4)² / 6 = 8/3.
        let mut s = WeightSpread::default();
        for w in [1.0f64, 1.0, 2.0] {
            s.add(w.ln());
        }
        assert!((s.effective_sample_size().unwrap() - 8.0 / 3.0).abs() < 1e-12);
        assert!((s.max_weight() - 2.0).abs() < 1e-12);
        assert!((s.max_share().unwrap() - 0.5).abs() < 1e-12);
    }
}
