//! Full-batch Adam on a training loss with early stopping on a held-out validation loss: the
//! trainer of every network ripe fits (π_D's Gaussian MLP in [`crate::ris::mlp`], the GAT
//! forward and inverse models in [`crate::grounding`]).
//!
//! # Formula
//! [`Adam`] steps on the training loss. With early stopping the parameters of the lowest validation loss are kept and training
//! stops after `patience` steps without a lower one.
//!
//! Losses are means over rows; [`mean_over_rows`] sums them over fixed chunks of rows added in
//! order, so a fit does not depend on the thread count.

use rayon::prelude::*;
use serde::Serialize;

use super::adam::Adam;

/// How to train.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MlpTraining {
    /// The most full-batch gradient steps.
    pub max_steps: usize,
    /// Adam's step size.
    pub learning_rate: f64,
    /// The share of episodes held out for validation (0 < share < 1).
    pub validation: f64,
    /// Stop after this many steps without a lower validation loss; the best step's network
    /// is kept.
    pub patience: usize,
    /// Seeds the initial weights and the split.
    pub seed: u64,
    /// Record the losses every this many steps (and at the last).
    pub record_every: usize,
    /// Keep the network of the lowest validation loss and stop after `patience` steps
    /// without a new one; `false`: take all `max_steps` and keep the last network (to follow
    /// an estimate along the steps, Fig. 5.8).
    pub early_stopping: bool,
}

impl Default for MlpTraining {
    fn default() -> Self {
        MlpTraining {
            max_steps: 2000,
            learning_rate: 0.01,
            validation: 0.2,
            patience: 100,
            seed: 0,
            record_every: 10,
            early_stopping: true,
        }
    }
}

/// One point of the loss curves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LossPoint {
    /// Gradient steps taken.
    pub step: usize,
    /// On the training split.
    pub train: f64,
    /// On the validation split.
    pub validation: f64,
}

/// The two splits of a fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// The rows the gradient is taken on.
    Train,
    /// The held-out rows.
    Validation,
}

/// A model with a flat parameter vector and a mean loss per split.
pub trait Trainable {
    /// θ.
    fn params(&self) -> Vec<f64>;
    /// Replaces θ.
    fn set_params(&mut self, params: &[f64]);
    /// The mean loss on `split`, and its gradient into `grad` when given.
    fn loss(&self, split: Split, grad: Option<&mut [f64]>) -> f64;
}

/// What a training run did; the model holds the kept parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Trained {
    /// The step whose parameters are kept: the lowest validation loss with early stopping,
    /// else the last.
    pub best_step: usize,
    /// Its validation loss.
    pub best_validation: f64,
    /// Steps taken before stopping.
    pub steps: usize,
    /// The loss curves.
    pub curve: Vec<LossPoint>,
}

/// Whether episode `ordinal` is held out: a fixed, seeded share of the episodes.
pub fn held_out(seed: u64, ordinal: u64, share: f64) -> bool {
    split_score(seed, ordinal) < share
}

/// The uniform number in [0, 1) of episode `ordinal` that [`held_out`] compares with the share.
fn split_score(seed: u64, ordinal: u64) -> f64 {
    let mut z =
        (seed ^ 0x6d6c_705f_7370_6c74).wrapping_add(ordinal.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    ((z >> 11) as f64) / ((1u64 << 53) as f64)
}

/// Rows of `episode` (each row's episode ordinal) split into (training, held-out) by
/// [`held_out`]; where that leaves a side empty and the rows hold two or more episodes, the
/// episode of the lowest score is held out (or the one of the highest kept for training)
/// instead, so that a handful of episodes (10 on the robot, Section 7.4.1.3) can still be
/// split. One episode, or none, leaves a side empty.
pub fn split_rows(seed: u64, episode: &[u64], share: f64) -> (Vec<usize>, Vec<usize>) {
    let mut held: Vec<bool> = episode.iter().map(|&e| held_out(seed, e, share)).collect();
    if episode.iter().any(|&e| e != episode[0]) {
        let key = |i: usize| (split_score(seed, episode[i]), episode[i]);
        let order = |a: &usize, b: &usize| key(*a).partial_cmp(&key(*b)).expect("finite scores");
        let rows = 0..episode.len();
        let flip = if !held.contains(&true) {
            rows.min_by(order)
        } else if !held.contains(&false) {
            rows.max_by(order)
        } else {
            None
        };
        if let Some(e) = flip.map(|i| episode[i]) {
            for (h, _) in held.iter_mut().zip(episode).filter(|(_, x)| **x == e) {
                *h = !*h;
            }
        }
    }
    (0..episode.len()).partition(|&i| !held[i])
}

/// Rows per chunk of a loss sum (fixed, so sums do not depend on the thread count).
const CHUNK: usize = 512;

/// The mean over `rows` of a loss that `chunk(rows, grad)` sums over a chunk of them (adding
/// its gradient into a zeroed `grad` of `n` parameters when one is wanted), with the mean
/// gradient into `grad`.
pub fn mean_over_rows(
    rows: &[usize],
    n: usize,
    grad: Option<&mut [f64]>,
    chunk: impl Fn(&[usize], Option<&mut [f64]>) -> f64 + Sync,
) -> f64 {
    let want_grad = grad.is_some();
    let parts: Vec<(f64, Vec<f64>)> = rows
        .par_chunks(CHUNK)
        .map(|rows| {
            let mut g = vec![0.0; if want_grad { n } else { 0 }];
            let loss = chunk(rows, want_grad.then_some(&mut g[..]));
            (loss, g)
        })
        .collect();
    let scale = 1.0 / rows.len().max(1) as f64;
    if let Some(grad) = grad {
        grad.fill(0.0);
        for (_, g) in &parts {
            grad.iter_mut().zip(g).for_each(|(a, b)| *a += b * scale);
        }
    }
    parts.iter().map(|(l, _)| l).sum::<f64>() * scale
}

/// Trains `model` with Adam under `training` (module docs), leaving it at the kept parameters.
pub fn train(model: &mut impl Trainable, training: &MlpTraining) -> Trained {
    let mut params = model.params();
    let n = params.len();
    let mut grad = vec![0.0; n];
    let mut adam = Adam::new(n, training.learning_rate);
    let mut best = (f64::INFINITY, 0, params.clone());
    let mut curve = Vec::new();
    let mut steps = 0;
    while steps < training.max_steps {
        let train_loss = model.loss(Split::Train, Some(&mut grad));
        let val_loss = model.loss(Split::Validation, None);
        if steps % training.record_every.max(1) == 0 {
            curve.push(LossPoint {
                step: steps,
                train: train_loss,
                validation: val_loss,
            });
        }
        if val_loss < best.0 {
            best = (val_loss, steps, params.clone());
        } else if training.early_stopping && steps - best.1 >= training.patience {
            break;
        }
        steps += 1;
        adam.step(&mut params, &grad);
        if params.iter().any(|p| !p.is_finite()) {
            params = model.params();
            break;
        }
        model.set_params(&params);
    }
    let last = (
        model.loss(Split::Train, None),
        model.loss(Split::Validation, None),
    );
    if curve.last().is_none_or(|p| p.step != steps) && last.0.is_finite() {
        curve.push(LossPoint {
            step: steps,
            train: last.0,
            validation: last.1,
        });
        if last.1 < best.0 {
            best = (last.1, steps, params.clone());
        }
    }
    if training.early_stopping {
        model.set_params(&best.2);
    } else {
        best = (last.1, steps, params);
    }
    Trained {
        best_step: best.1,
        best_validation: best.0,
        steps,
        curve,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Least squares for one weight: loss = mean ½ (w x − y)² over rows, x = row, y = 2 row.
    struct Line {
        w: f64,
        train: Vec<usize>,
        validation: Vec<usize>,
    }

    impl Trainable for Line {
        fn params(&self) -> Vec<f64> {
            vec![self.w]
        }
        fn set_params(&mut self, p: &[f64]) {
            self.w = p[0];
        }
        fn loss(&self, split: Split, grad: Option<&mut [f64]>) -> f64 {
            let rows = match split {
                Split::Train => &self.train,
                Split::Validation => &self.validation,
            };
            mean_over_rows(rows, 1, grad, |rows, g| {
                let mut loss = 0.0;
                let mut dw = 0.0;
                for &r in rows {
                    let x = r as f64 / 1000.0;
                    let e = self.w * x - 2.0 * x;
                    loss += 0.5 * e * e;
                    dw += e * x;
                }
                if let Some(g) = g {
                    g[0] += dw;
                }
                loss
            })
        }
    }

    #[test]
    fn mean_over_rows_is_the_mean() {
        // Rows 0..1500 in three chunks: mean of r is 749.5, of the gradient r² / 2 too.
        let rows: Vec<usize> = (0..1500).collect();
        let mut g = [0.0];
        let mean = mean_over_rows(&rows, 1, Some(&mut g), |rows, grad| {
            if let Some(grad) = grad {
                grad[0] += rows.iter().map(|&r| r as f64 * 2.0).sum::<f64>();
            }
            rows.iter().map(|&r| r as f64).sum()
        });
        assert_eq!(mean, 749.5);
        assert_eq!(g[0], 1499.0);
    }

    #[test]
    fn adam_fits_a_line_and_keeps_the_best_step() {
        let mut line = Line {
            w: 0.0,
            train: (0..1000).collect(),
            validation: (1000..1200).collect(),
        };
        let training = MlpTraining {
            max_steps: 3000,
            learning_rate: 0.05,
            ..MlpTraining::default()
        };
        let run = train(&mut line, &training);
        assert!((line.w - 2.0).abs() < 1e-3, "w = {}", line.w);
        assert!(run.steps <= training.max_steps);
        let lowest = run
            .curve
            .iter()
            .map(|p| p.validation)
            .fold(f64::INFINITY, f64::min);
        assert!(run.best_validation <= lowest);
    }

    #[test]
    fn held_out_takes_about_its_share() {
        let held = (0..10_000).filter(|&e| held_out(3, e, 0.2)).count();
        // Binomial(10⁴, 0.2): sd 40, so ±200 is 5 sd.
        assert!((held as i64 - 2000).abs() < 200, "{held}");
    }

    #[test]
    fn a_split_of_a_few_episodes_leaves_neither_side_empty() {
        // Two rows per episode. Over seeds, 3 episodes at a share of 0.2 hold none out about
        // half the time (0.8³) and 3 at 0.9 hold all out about 73% of the time: each side then
        // gets the episode of the extreme score, both of its rows.
        let episode: Vec<u64> = [4, 4, 7, 7, 9, 9].to_vec();
        let (mut moved_in, mut moved_out) = (0, 0);
        for seed in 0..40 {
            for share in [0.2, 0.9] {
                let (train, validation) = split_rows(seed, &episode, share);
                assert!(
                    !train.is_empty() && !validation.is_empty(),
                    "{seed} {share}"
                );
                assert_eq!(train.len() + validation.len(), 6);
                for rows in [&train, &validation] {
                    assert!(rows.windows(2).all(|w| w[0] < w[1]));
                    assert!(rows.iter().all(|&i| rows.contains(&(i ^ 1))), "{rows:?}");
                }
                let natural = episode
                    .iter()
                    .filter(|&&e| held_out(seed, e, share))
                    .count();
                moved_in += usize::from(natural == 0);
                moved_out += usize::from(natural == 6);
                if natural == 0 {
                    let lowest = [4, 7, 9]
                        .into_iter()
                        .min_by(|a, b| split_score(seed, *a).total_cmp(&split_score(seed, *b)))
                        .unwrap();
                    assert!(validation.iter().all(|&i| episode[i] == lowest));
                } else if natural < 6 {
                    let want: Vec<usize> = (0..6)
                        .filter(|&i| held_out(seed, episode[i], share))
                        .collect();
                    assert_eq!(validation, want);
                }
            }
        }
        assert!(moved_in > 5 && moved_out > 5, "{moved_in} {moved_out}");
        // One episode cannot be split.
        let (train, validation) = split_rows(1, &[3, 3, 3], 0.2);
        assert!(train.is_empty() || validation.is_empty());
    }
}
