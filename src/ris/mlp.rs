//! π_D as a Gaussian with an MLP mean, A ~ N(net(S_t), diag σ²) with a state-independent σ
//! (Sections 5.4 and 5.5.2.4–5.5.2.5), fitted by gradient descent (Adam) on the negative
//! log-likelihood of the logged actions, with a held-out validation split of the episodes and
//! early stopping on the validation loss.
//!
//! Unlike counts and least squares, gradient descent needs several passes over the data, so
//! the (S_t, A_t) pairs are held in memory (`state_dim + action_dim` floats a step). Every
//! gradient is a sum over fixed chunks of steps added in order, so a fit does not depend on
//! the thread count.

use rand::SeedableRng;
use serde::Serialize;

use crate::domains::env::EnvRng;
use crate::error::{Error, Result};
use crate::io::{Episodes, ValuesRef};
pub use crate::learn::train::{LossPoint, MlpTraining};
use crate::learn::train::{Split, Trainable, mean_over_rows, split_rows, train as train_adam};
use crate::policies::Policy;
use crate::policies::gaussian_mlp::GaussianMlpPolicy;
use crate::policies::mlp::{Activation, Mlp};

/// The network: `hidden_layers` tanh layers of `width` units (0 layers: a mean linear in S_t).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MlpArchitecture {
    /// Hidden layers, 0 to 3 in the dissertation.
    pub hidden_layers: usize,
    /// Units per hidden layer.
    pub width: usize,
}

impl std::fmt::Display for MlpArchitecture {
    /// `mlp:LAYERSxWIDTH`, as `--behavior-model` takes it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.hidden_layers {
            0 => f.write_str("mlp:0"),
            layers => write!(f, "mlp:{layers}x{}", self.width),
        }
    }
}

/// A trained π_D.
#[derive(Debug)]
pub struct MlpFit {
    /// The network of the lowest validation loss.
    pub policy: GaussianMlpPolicy,
    /// The architecture.
    pub architecture: MlpArchitecture,
    /// The step whose network is kept: the lowest validation loss with early stopping, else
    /// the last.
    pub best_step: usize,
    /// Its loss (mean negative log-likelihood per validation step).
    pub best_validation: f64,
    /// Steps taken before stopping.
    pub steps: usize,
    /// The loss curves.
    pub curve: Vec<LossPoint>,
    /// Steps in the training and validation splits.
    pub split: (usize, usize),
    /// Σ ln π_D(A_t|S_t) over every step (both splits), with the kept network.
    pub log_likelihood: f64,
}

/// The (S_t, A_t) pairs of a log, in row order, with each step's episode ordinal.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MlpData {
    dims: Option<(usize, usize)>,
    states: Vec<f64>,
    actions: Vec<f64>,
    /// The ordinal of each step's episode among the episodes added.
    episode: Vec<u64>,
    episodes: u64,
}

impl MlpData {
    /// No data.
    pub fn new() -> Self {
        MlpData::default()
    }

    /// Steps held.
    pub fn len(&self) -> usize {
        self.episode.len()
    }

    /// Whether no step is held.
    pub fn is_empty(&self) -> bool {
        self.episode.is_empty()
    }

    /// Appends the steps of `episodes` (vector states and actions decoded).
    ///
    /// # Errors
    /// A usage error for discrete states or actions, or lengths that change.
    pub fn add_episodes(&mut self, episodes: &Episodes<'_>) -> Result<()> {
        let (s, a) = super::linear::state_action(episodes)?;
        let (ValuesRef::Vector { dim: ds, data: sd }, ValuesRef::Vector { dim: da, data: ad }) =
            (s, a)
        else {
            return Err(Error::usage(
                "an MLP π_D needs real (vector) states and actions; use counts for discrete ones",
            ));
        };
        if *self.dims.get_or_insert((ds, da)) != (ds, da) {
            return Err(Error::usage(
                "state or action lengths change within the log",
            ));
        }
        self.states.extend_from_slice(sd);
        self.actions.extend_from_slice(ad);
        for range in episodes.ranges() {
            let ordinal = self.episodes;
            self.episode
                .extend(std::iter::repeat_n(ordinal, range.len()));
            self.episodes += 1;
        }
        Ok(())
    }

    /// Appends `other`, whose rows come after these.
    pub fn merge(&mut self, other: MlpData) {
        if self.dims.is_none() {
            self.dims = other.dims;
        }
        self.states.extend(other.states);
        self.actions.extend(other.actions);
        let offset = self.episodes;
        self.episode
            .extend(other.episode.iter().map(|e| e + offset));
        self.episodes += other.episodes;
    }
}

/// Mean −ln π(A|S) over `rows` of `data`, and its gradient with respect to the policy's
/// parameters (the network's, then λ = ln σ) into `grad` when given: one forward and one
/// backward pass a step, with ∂/∂μ = −(a − μ)/σ² and ∂/∂λ_j = 1 − z_j².
fn loss(
    policy: &GaussianMlpPolicy,
    rows: &[usize],
    data: &MlpData,
    (ds, da): (usize, usize),
    grad: Option<&mut [f64]>,
) -> f64 {
    let net = policy.net();
    let log_std = policy.log_std();
    let inv_var: Vec<f64> = log_std.iter().map(|l| (-2.0 * l).exp()).collect();
    let constant =
        log_std.iter().sum::<f64>() + 0.5 * da as f64 * (2.0 * std::f64::consts::PI).ln();
    let (n_net, n) = (net.params().len(), policy.num_params());
    mean_over_rows(rows, n, grad, |chunk, mut g| {
        let want_grad = g.is_some();
        let mut acts = vec![0.0; net.activations_len()];
        let mut deltas = vec![0.0; net.deltas_len()];
        let mut g_out = vec![0.0; da];
        let mut step = vec![0.0; if want_grad { n_net } else { 0 }];
        let mut nll = 0.0;
        for &i in chunk {
            let s = &data.states[i * ds..(i + 1) * ds];
            let a = &data.actions[i * da..(i + 1) * da];
            let mu = net.forward_into(s, &mut acts);
            let mut half_z2 = 0.0;
            for j in 0..da {
                let r = a[j] - mu[j];
                half_z2 += 0.5 * r * r * inv_var[j];
                g_out[j] = -r * inv_var[j];
                if let Some(g) = g.as_deref_mut() {
                    g[n_net + j] += 1.0 - r * r * inv_var[j];
                }
            }
            nll += half_z2 + constant;
            if let Some(g) = g.as_deref_mut() {
                net.backward(&acts, &g_out, &mut step, &mut deltas);
                g[..n_net].iter_mut().zip(&step).for_each(|(g, s)| *g += s);
            }
        }
        nll
    })
}

/// The negative log-likelihood of a π_D on the two splits of a log, for Adam.
struct Nll<'a> {
    policy: GaussianMlpPolicy,
    data: &'a MlpData,
    dims: (usize, usize),
    train: Vec<usize>,
    validation: Vec<usize>,
}

impl Trainable for Nll<'_> {
    fn params(&self) -> Vec<f64> {
        self.policy.params()
    }

    fn set_params(&mut self, params: &[f64]) {
        self.policy.set_params(params);
    }

    fn loss(&self, split: Split, grad: Option<&mut [f64]>) -> f64 {
        let rows = match split {
            Split::Train => &self.train,
            Split::Validation => &self.validation,
        };
        loss(&self.policy, rows, self.data, self.dims, grad)
    }
}

/// Fits π_D of `architecture` on `data` (Section 5.5.2.4): Adam on the mean negative
/// log-likelihood of the training split, stopping early on the validation split.
///
/// # Errors
/// A usage error for no data, a split that leaves either side empty, or bad settings.
pub fn fit_mlp(
    data: &MlpData,
    architecture: MlpArchitecture,
    training: &MlpTraining,
) -> Result<MlpFit> {
    if !(training.validation > 0.0 && training.validation < 1.0) {
        return Err(Error::usage(
            "the validation share must lie strictly between 0 and 1",
        ));
    }
    if training.max_steps == 0 || training.learning_rate.is_nan() || training.learning_rate <= 0.0 {
        return Err(Error::usage(
            "an MLP fit needs at least one step and a positive step size",
        ));
    }
    if architecture.hidden_layers > 0 && architecture.width == 0 {
        return Err(Error::usage("hidden layers need at least one unit"));
    }
    let (ds, da) = data
        .dims
        .ok_or_else(|| Error::usage("the log has no steps to fit π_D on"))?;
    let (train, validation) = split_rows(training.seed, &data.episode, training.validation);
    if train.is_empty() || validation.is_empty() {
        return Err(Error::usage(format!(
            "{} episode(s) cannot hold out {:.0}% of them for validation",
            data.episodes,
            training.validation * 100.0
        )));
    }
    let mut sizes = vec![ds];
    sizes.extend(std::iter::repeat_n(
        architecture.width,
        architecture.hidden_layers,
    ));
    sizes.push(da);
    let mut rng = EnvRng::seed_from_u64(training.seed);
    let net = Mlp::glorot(&sizes, Activation::Tanh, &mut rng).map_err(Error::usage)?;
    // σ starts at the spread of the logged actions.
    let log_std: Vec<f64> = (0..da)
        .map(|j| {
            let col = data.actions.iter().skip(j).step_by(da);
            let n = data.len() as f64;
            let mean = col.clone().sum::<f64>() / n;
            let var = col.map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
            0.5 * var.max(1e-12).ln()
        })
        .collect();
    let policy = GaussianMlpPolicy::new(net, &log_std, true).map_err(Error::Internal)?;
    let split = (train.len(), validation.len());
    let mut nll = Nll {
        policy,
        data,
        dims: (ds, da),
        train,
        validation,
    };
    let run = train_adam(&mut nll, training);
    let policy = nll.policy;
    let all: Vec<usize> = (0..data.len()).collect();
    let log_likelihood = -loss(&policy, &all, data, (ds, da), None) * data.len() as f64;
    Ok(MlpFit {
        policy,
        architecture,
        best_step: run.best_step,
        best_validation: run.best_validation,
        steps: run.steps,
        curve: run.curve,
        split,
        log_likelihood,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::env::Point;
    use rand::RngExt;

    /// n episodes of 10 steps of A = tanh(2 s₀) − s₁ + 0.3 Z, s ~ U[−1, 1]².
    fn nonlinear_data(n: u64, seed: u64) -> MlpData {
        let mut rng = EnvRng::seed_from_u64(seed);
        let mut data = MlpData::new();
        data.dims = Some((2, 1));
        for e in 0..n {
            for _ in 0..10 {
                let s: [f64; 2] = [
                    rng.random::<f64>() * 2.0 - 1.0,
                    rng.random::<f64>() * 2.0 - 1.0,
                ];
                let z = crate::domains::noise::standard_normal(&mut rng);
                data.states.extend(s);
                data.actions.push((2.0 * s[0]).tanh() - s[1] + 0.3 * z);
                data.episode.push(e);
            }
            data.episodes += 1;
        }
        data
    }

    #[test]
    fn recovers_a_nonlinear_mean_and_its_noise() {
        let data = nonlinear_data(300, 1);
        let training = MlpTraining {
            max_steps: 1500,
            learning_rate: 0.02,
            ..MlpTraining::default()
        };
        let fit = fit_mlp(
            &data,
            MlpArchitecture {
                hidden_layers: 1,
                width: 16,
            },
            &training,
        )
        .expect("a fit");
        let sigma = fit.policy.log_std()[0].exp();
        assert!((sigma - 0.3).abs() < 0.03, "σ̂ = {sigma}");
        // The mean at a few points, against the truth.
        for s in [[0.5, 0.0], [-0.5, 0.5], [0.0, -0.8]] {
            let mut mu = [0.0];
            fit.policy.mean(&Point::Vector(s.to_vec()), &mut mu);
            let truth = (2.0 * s[0]).tanh() - s[1];
            assert!(
                (mu[0] - truth).abs() < 0.1,
                "μ({s:?}) = {} vs {truth}",
                mu[0]
            );
        }
        // A linear mean (no hidden layer) cannot fit tanh: its validation loss is higher.
        let linear = fit_mlp(
            &data,
            MlpArchitecture {
                hidden_layers: 0,
                width: 0,
            },
            &training,
        )
        .expect("a fit");
        let val = |f: &MlpFit| {
            f.curve
                .iter()
                .map(|p| p.validation)
                .fold(f64::INFINITY, f64::min)
        };
        assert!(
            val(&linear) > val(&fit) + 0.02,
            "{} vs {}",
            val(&linear),
            val(&fit)
        );
        assert!(
            fit.curve.first().expect("a curve").train > fit.curve.last().expect("a curve").train
        );
        assert_eq!(fit.split.0 + fit.split.1, data.len());
    }

    #[test]
    fn early_stopping_keeps_the_best_validation_step() {
        // Few episodes and a wide net: the validation loss turns up and training stops.
        let data = nonlinear_data(12, 2);
        let training = MlpTraining {
            max_steps: 5000,
            learning_rate: 0.03,
            patience: 50,
            record_every: 1,
            validation: 0.4,
            ..MlpTraining::default()
        };
        let fit = fit_mlp(
            &data,
            MlpArchitecture {
                hidden_layers: 2,
                width: 32,
            },
            &training,
        )
        .expect("a fit");
        assert!(
            fit.steps < training.max_steps,
            "no early stop in {} steps",
            fit.steps
        );
        let best = fit
            .curve
            .iter()
            .min_by(|a, b| a.validation.total_cmp(&b.validation))
            .expect("a curve");
        assert_eq!(best.step, fit.best_step);
        assert_eq!(fit.steps - fit.best_step, training.patience);
    }

    #[test]
    fn same_fit_on_one_and_two_threads() {
        let data = nonlinear_data(40, 3);
        let training = MlpTraining {
            max_steps: 50,
            ..MlpTraining::default()
        };
        let arch = MlpArchitecture {
            hidden_layers: 2,
            width: 8,
        };
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool")
                .install(|| {
                    fit_mlp(&data, arch, &training)
                        .expect("a fit")
                        .policy
                        .params()
                })
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn bad_settings_are_usage_errors() {
        let data = nonlinear_data(3, 4);
        let arch = MlpArchitecture {
            hidden_layers: 1,
            width: 4,
        };
        for training in [
            MlpTraining {
                validation: 0.0,
                ..MlpTraining::default()
            },
            MlpTraining {
                max_steps: 0,
                ..MlpTraining::default()
            },
        ] {
            assert!(fit_mlp(&data, arch, &training).is_err(), "{training:?}");
        }
        assert!(fit_mlp(&MlpData::new(), arch, &MlpTraining::default()).is_err());
        // One episode cannot be split; three can, even at a share that holds out all of them
        // (one goes back to training).
        assert!(fit_mlp(&nonlinear_data(1, 4), arch, &MlpTraining::default()).is_err());
        let nearly_all = MlpTraining {
            validation: 0.999_999,
            max_steps: 5,
            ..MlpTraining::default()
        };
        assert!(fit_mlp(&data, arch, &nearly_all).is_ok());
    }
}
