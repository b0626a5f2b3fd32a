//! The regressions GAT's models are made of, and the choice among them on held-out episodes:
//! least squares (a linear map with an intercept) and MLPs trained by Adam with early stopping
//! ([`crate::learn::train`]), with targets optionally encoded as sine and cosine.
//!
//! # Formula
//! - Linear: ŷ = Wᵀ (1, u), W the minimum-norm least-squares solution W = V Σ⁺ Uᵀ Y of the
//!   design X = U Σ Vᵀ (faer's thin SVD; singular values below 10⁻¹² σ_max are treated as 0,
//!   so exactly collinear inputs, such as x_t = a_{t−1} in a simulator whose joints follow
//!   their commands at once, still give the exact predictions).
//! - MLP: tanh layers on inputs standardised by the training rows' mean and deviation, trained
//!   on the mean of ½‖ŷ − y‖² over standardised targets.
//! - Sine–cosine targets (Section 7.4.1.1): the model predicts (sin y_j, cos y_j) for each
//!   target angle y_j and the prediction is atan2(ŝ_j, ĉ_j).
//!
//! Model selection: the episodes are split by [`crate::learn::train::held_out`]; each candidate
//! is fitted on the training episodes (the MLP stops early on the held-out ones) and scored by
//! the mean squared error of its decoded predictions on the held-out episodes; the lowest wins.

use faer::Mat;
use rand::SeedableRng;
use serde::Serialize;

use super::history::Samples;
use crate::domains::env::EnvRng;
use crate::error::{Error, Result};
use crate::learn::train::{MlpTraining, Split, Trainable, mean_over_rows, split_rows, train};
use crate::policies::mlp::{Activation, Mlp};
use crate::ris::mlp::MlpArchitecture;

/// Relative size below which a singular value of the design counts as 0.
const RCOND: f64 = 1e-12;

/// How targets are represented to the regression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Encoding {
    /// y itself.
    #[default]
    Raw,
    /// (sin y, cos y), decoded by atan2 (angles in (−π, π\]).
    SinCos,
}

impl Encoding {
    /// The encoded width of `dim` targets.
    pub fn width(self, dim: usize) -> usize {
        match self {
            Encoding::Raw => dim,
            Encoding::SinCos => 2 * dim,
        }
    }

    fn encode(self, y: &[f64], out: &mut Vec<f64>) {
        match self {
            Encoding::Raw => out.extend_from_slice(y),
            Encoding::SinCos => y.iter().for_each(|v| out.extend([v.sin(), v.cos()])),
        }
    }

    fn decode(self, z: &[f64], out: &mut [f64]) {
        match self {
            Encoding::Raw => out.copy_from_slice(z),
            Encoding::SinCos => out
                .iter_mut()
                .zip(z.chunks_exact(2))
                .for_each(|(o, sc)| *o = sc[0].atan2(sc[1])),
        }
    }
}

/// A candidate model class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelSpec {
    /// Least squares.
    Linear,
    /// Least squares of each joint's target on that joint's own inputs alone
    /// ([`fit_per_joint_linear`]).
    PerJointLinear,
    /// An MLP of this architecture.
    Mlp(MlpArchitecture),
}

impl std::fmt::Display for ModelSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModelSpec::Linear => f.write_str("linear"),
            ModelSpec::PerJointLinear => f.write_str(PER_JOINT_LINEAR),
            ModelSpec::Mlp(a) => write!(f, "{a}"),
        }
    }
}

impl std::str::FromStr for ModelSpec {
    type Err = Error;

    /// `linear` or `mlp:LAYERSxWIDTH`, as [`crate::ris::BehaviorClass`] reads them, or
    /// `per-joint-linear`.
    fn from_str(s: &str) -> Result<Self> {
        let bad = || {
            Error::usage(format!(
                "unknown model {s:?}: expected linear, {PER_JOINT_LINEAR} or mlp:LAYERSxWIDTH"
            ))
        };
        if s == PER_JOINT_LINEAR {
            return Ok(ModelSpec::PerJointLinear);
        }
        match s.parse::<crate::ris::BehaviorClass>().map_err(|_| bad())? {
            crate::ris::BehaviorClass::Linear { degree: 1 } => Ok(ModelSpec::Linear),
            crate::ris::BehaviorClass::Mlp(arch) => Ok(ModelSpec::Mlp(arch)),
            _ => Err(bad()),
        }
    }
}

/// [`ModelSpec::PerJointLinear`]'s name.
const PER_JOINT_LINEAR: &str = "per-joint-linear";

impl ModelSpec {
    /// The coefficients a model of this class with `inputs` inputs and `targets` targets,
    /// encoded by `encoding`, fits: (1 + inputs)·width for a linear map, width·(1 + inputs/J)
    /// for a per-joint one ([`fit_per_joint_linear`]); `None` for an MLP.
    pub fn free_coefficient_count(
        self,
        inputs: usize,
        targets: usize,
        encoding: Encoding,
    ) -> Option<usize> {
        let width = encoding.width(targets);
        match self {
            ModelSpec::Linear => Some((inputs + 1) * width),
            ModelSpec::PerJointLinear => Some(
                (0..targets)
                    .map(|j| (1 + own_inputs(j, inputs, targets).count()) * (width / targets))
                    .sum(),
            ),
            ModelSpec::Mlp(_) => None,
        }
    }
}

/// The inputs j, J + j, 2J + j, … of joint `j` of `joints` in an input of `inputs` values in
/// blocks of J (the windows of [`super::history`]): those a per-joint map fits joint j's
/// targets on.
fn own_inputs(j: usize, inputs: usize, joints: usize) -> impl Iterator<Item = usize> {
    (j..inputs).step_by(joints)
}

/// A fitted regression u ↦ ŷ.
#[derive(Debug, Clone, PartialEq)]
pub struct Regressor {
    encoding: Encoding,
    inputs: usize,
    targets: usize,
    kind: Kind,
    /// For a linear map: whether each target reads only its own joint's inputs.
    per_joint: bool,
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    /// W, (1 + inputs) × width row-major.
    Linear(Vec<f64>),
    /// The network on standardised inputs, and the scalings of inputs and outputs.
    Mlp {
        net: Mlp,
        input_shift: Vec<f64>,
        input_scale: Vec<f64>,
        output_shift: Vec<f64>,
        output_scale: Vec<f64>,
    },
}

impl Regressor {
    /// Input length.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Target length.
    pub fn targets(&self) -> usize {
        self.targets
    }

    /// The linear map's coefficients W ((1 + inputs) rows: the intercept, then one per input;
    /// one column per encoded target), for a linear regressor.
    pub fn coefficients(&self) -> Option<&[f64]> {
        match &self.kind {
            Kind::Linear(w) => Some(w),
            Kind::Mlp { .. } => None,
        }
    }

    /// The indices into [`Regressor::coefficients`] that its class lets differ from 0: all of
    /// them for a linear map, those of each joint's own inputs for a per-joint one
    /// ([`fit_per_joint_linear`]); none for an MLP.
    pub fn free_coefficients(&self) -> Vec<usize> {
        let Kind::Linear(w) = &self.kind else {
            return Vec::new();
        };
        if !self.per_joint {
            return (0..w.len()).collect();
        }
        let (joints, width) = (self.targets, self.encoding.width(self.targets));
        let per = width / joints;
        let mut free = Vec::new();
        for j in 0..joints {
            // Row 0 is the intercept, row 1 + i input i.
            for row in std::iter::once(0).chain(own_inputs(j, self.inputs, joints).map(|i| i + 1)) {
                free.extend(row * width + j * per..row * width + (j + 1) * per);
            }
        }
        free.sort_unstable();
        free
    }

    /// The linear regressor of the same shape and encoding with coefficients `w`; `None` for
    /// an MLP or a `w` of another length. A per-joint map stays one while `w` is 0 off its
    /// free coefficients, and becomes a full linear map otherwise.
    pub fn with_coefficients(&self, w: Vec<f64>) -> Option<Regressor> {
        match &self.kind {
            Kind::Linear(old) if old.len() == w.len() => {
                let mut zero = w.iter().map(|&v| v == 0.0).collect::<Vec<_>>();
                self.free_coefficients()
                    .into_iter()
                    .for_each(|i| zero[i] = true);
                Some(Regressor {
                    per_joint: self.per_joint && zero.into_iter().all(|z| z),
                    kind: Kind::Linear(w),
                    ..self.clone()
                })
            }
            _ => None,
        }
    }

    /// ŷ(u) into `out` (`u.len() == inputs()`, `out.len() == targets()`). A per-joint map
    /// reads only each joint's own inputs: the dense sum less its terms x·0, in the same order.
    pub fn predict(&self, u: &[f64], out: &mut [f64]) {
        let width = self.encoding.width(self.targets);
        let mut z = vec![0.0; width];
        match &self.kind {
            Kind::Linear(w) if self.per_joint => {
                let (joints, per) = (self.targets, width / self.targets);
                for (c, zc) in z.iter_mut().enumerate() {
                    // Column c's intercept, then its joint's inputs' rows in order.
                    *zc = own_inputs(c / per, self.inputs, joints)
                        .fold(w[c], |acc, i| acc + u[i] * w[(1 + i) * width + c]);
                }
            }
            Kind::Linear(w) => {
                z.copy_from_slice(&w[..width]);
                for (row, &x) in w[width..].chunks_exact(width).zip(u) {
                    z.iter_mut().zip(row).for_each(|(a, b)| *a += x * b);
                }
            }
            Kind::Mlp {
                net,
                input_shift,
                input_scale,
                output_shift,
                output_scale,
            } => {
                let x: Vec<f64> = u
                    .iter()
                    .zip(input_shift.iter().zip(input_scale))
                    .map(|(v, (m, s))| (v - m) / s)
                    .collect();
                net.forward(&x, &mut z);
                z.iter_mut()
                    .zip(output_shift.iter().zip(output_scale))
                    .for_each(|(v, (m, s))| *v = *v * s + m);
            }
        }
        self.encoding.decode(&z, out);
    }

    /// The mean squared error per target coordinate of the decoded predictions on `rows`.
    pub fn mse(&self, samples: &Samples, rows: &[usize]) -> f64 {
        let mut pred = vec![0.0; self.targets];
        let mut total = 0.0;
        for &i in rows {
            let (u, y) = samples.row(i);
            self.predict(u, &mut pred);
            total += pred
                .iter()
                .zip(y)
                .map(|(p, t)| (p - t).powi(2))
                .sum::<f64>();
        }
        total / (rows.len() * self.targets).max(1) as f64
    }
}

/// A fitted [`Regressor`] as a file: the numbers [`Regressor::predict`] computes with.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegressorFile {
    /// How the targets are encoded: z holds y (`raw`) or (sin y_j, cos y_j) per target
    /// (`sin_cos`, decoded by atan2).
    pub encoding: Encoding,
    /// The input's length.
    pub inputs: usize,
    /// The targets' count (before encoding).
    pub targets: usize,
    /// The map u ↦ z.
    pub model: ModelFile,
}

/// The map of a [`RegressorFile`] from the input u to the encoded targets z.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ModelFile {
    /// z = W^T (1, u): `coefficients` row-major, 1 + inputs rows (the intercept first) of
    /// one column per encoded target.
    Linear {
        /// W.
        coefficients: Vec<f64>,
    },
    /// z = net((u − input_shift) / input_scale) · output_scale + output_shift, elementwise.
    Mlp {
        /// The hidden layers' nonlinearity.
        activation: Activation,
        /// The layers, as policy files write them.
        layers: Vec<crate::policies::mlp::LayerSpec>,
        /// Per input.
        input_shift: Vec<f64>,
        /// Per input.
        input_scale: Vec<f64>,
        /// Per encoded target.
        output_shift: Vec<f64>,
        /// Per encoded target.
        output_scale: Vec<f64>,
    },
}

impl Regressor {
    /// The regressor as a file.
    pub fn to_file(&self) -> RegressorFile {
        let model = match &self.kind {
            Kind::Linear(w) => ModelFile::Linear {
                coefficients: w.clone(),
            },
            Kind::Mlp {
                net,
                input_shift,
                input_scale,
                output_shift,
                output_scale,
            } => ModelFile::Mlp {
                activation: net.activation(),
                layers: net.to_layers(),
                input_shift: input_shift.clone(),
                input_scale: input_scale.clone(),
                output_shift: output_shift.clone(),
                output_scale: output_scale.clone(),
            },
        };
        RegressorFile {
            encoding: self.encoding,
            inputs: self.inputs,
            targets: self.targets,
            model,
        }
    }
}

/// The score of one candidate in model selection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CandidateScore {
    /// The model class.
    pub spec: ModelSpec,
    /// Mean squared error on the training episodes.
    pub train_mse: f64,
    /// Mean squared error on the held-out episodes.
    pub validation_mse: f64,
}

/// The chosen model and every candidate's score.
#[derive(Debug, Clone, PartialEq)]
pub struct Selected {
    /// The candidate of the lowest validation error, fitted on the training episodes.
    pub model: Regressor,
    /// Its class.
    pub spec: ModelSpec,
    /// All candidates, in the order given.
    pub scores: Vec<CandidateScore>,
}

/// Fits each of `candidates` to `samples` and keeps the best on the held-out episodes
/// (module docs); `training` sets the split (its `validation` share and `seed`) and the MLPs'
/// training.
///
/// # Errors
/// A usage error for no candidate, a split that leaves a side empty, or bad MLP settings.
pub fn select(
    samples: &Samples,
    candidates: &[ModelSpec],
    encoding: Encoding,
    training: &MlpTraining,
) -> Result<Selected> {
    if candidates.is_empty() {
        return Err(Error::usage("model selection needs at least one candidate"));
    }
    if !(training.validation > 0.0 && training.validation < 1.0) {
        return Err(Error::usage(
            "the validation share must lie strictly between 0 and 1",
        ));
    }
    let (train_rows, validation_rows) =
        split_rows(training.seed, &samples.episode, training.validation);
    if train_rows.is_empty() || validation_rows.is_empty() {
        return Err(Error::usage(format!(
            "{} rows of fewer than 2 episodes cannot hold out {:.0}% of them for validation",
            samples.len(),
            training.validation * 100.0
        )));
    }
    let mut best: Option<(f64, Regressor, ModelSpec)> = None;
    let mut scores = Vec::new();
    for &spec in candidates {
        let model = match spec {
            ModelSpec::Linear => fit_linear(samples, &train_rows, encoding)?,
            ModelSpec::PerJointLinear => fit_per_joint_linear(samples, &train_rows, encoding)?,
            ModelSpec::Mlp(arch) => fit_mlp(
                samples,
                (&train_rows, &validation_rows),
                arch,
                encoding,
                training,
            )?,
        };
        let score = CandidateScore {
            spec,
            train_mse: model.mse(samples, &train_rows),
            validation_mse: model.mse(samples, &validation_rows),
        };
        if best.as_ref().is_none_or(|b| score.validation_mse < b.0) {
            best = Some((score.validation_mse, model, spec));
        }
        scores.push(score);
    }
    let (_, model, spec) = best.ok_or_else(|| Error::Internal("no candidate kept".into()))?;
    Ok(Selected {
        model,
        spec,
        scores,
    })
}

/// Least squares on `rows` (module docs).
///
/// # Errors
/// A usage error for no rows; an internal error if the SVD fails.
pub fn fit_linear(samples: &Samples, rows: &[usize], encoding: Encoding) -> Result<Regressor> {
    let (p, dt) = (samples.inputs_dim, samples.targets_dim);
    let width = encoding.width(dt);
    let columns: Vec<usize> = (0..p).collect();
    let targets: Vec<usize> = (0..width).collect();
    let w = least_squares(samples, rows, encoding, (&columns, &targets))?;
    Ok(Regressor {
        encoding,
        inputs: p,
        targets: dt,
        kind: Kind::Linear(w),
        per_joint: false,
    })
}

/// Least squares on `rows` of each joint's targets on that joint's own inputs: with J
/// targets and an input of blocks of J (the windows of [`super::history`]: x_t, …, a_t, one
/// value per joint each), target j is fitted on the intercept and inputs j, J + j, 2J + j, …
/// alone, and every other coefficient of W is 0. Where each joint's actuator answers only its
/// own command, as every joint of the bundled worlds does, this is the model's true
/// structure; a full linear map fitted on one gait also learns the gait's correlations between
/// joints, which hold for no other gait.
///
/// # Errors
/// A usage error for no rows or an input that is not blocks of J; an internal error if an SVD
/// fails.
pub fn fit_per_joint_linear(
    samples: &Samples,
    rows: &[usize],
    encoding: Encoding,
) -> Result<Regressor> {
    let (p, dt) = (samples.inputs_dim, samples.targets_dim);
    if dt == 0 || !p.is_multiple_of(dt) {
        return Err(Error::usage(format!(
            "a per-joint model needs inputs in blocks of its {dt} targets, got {p} inputs"
        )));
    }
    let width = encoding.width(dt);
    let per = width / dt;
    let mut w = vec![0.0; (p + 1) * width];
    for j in 0..dt {
        let columns: Vec<usize> = own_inputs(j, p, dt).collect();
        let targets: Vec<usize> = (j * per..(j + 1) * per).collect();
        let wj = least_squares(samples, rows, encoding, (&columns, &targets))?;
        // wj has 1 + columns.len() rows (the intercept first) of targets.len() columns.
        for (r, row) in wj.chunks_exact(per).enumerate() {
            let at = if r == 0 { 0 } else { 1 + columns[r - 1] };
            w[at * width + j * per..at * width + (j + 1) * per].copy_from_slice(row);
        }
    }
    Ok(Regressor {
        encoding,
        inputs: p,
        targets: dt,
        kind: Kind::Linear(w),
        per_joint: true,
    })
}

/// The minimum-norm least-squares W of the encoded targets `targets` on the intercept and
/// the inputs `columns`, over `rows` (module docs): 1 + columns.len() rows of
/// targets.len() values, row-major.
fn least_squares(
    samples: &Samples,
    rows: &[usize],
    encoding: Encoding,
    (columns, targets): (&[usize], &[usize]),
) -> Result<Vec<f64>> {
    if rows.is_empty() {
        return Err(Error::usage("least squares needs at least one row"));
    }
    let p = columns.len();
    let width = targets.len();
    let x = Mat::from_fn(rows.len(), p + 1, |r, c| {
        if c == 0 {
            1.0
        } else {
            samples.row(rows[r]).0[columns[c - 1]]
        }
    });
    let mut row_encoded = Vec::new();
    let mut encoded = Vec::with_capacity(rows.len() * width);
    for &i in rows {
        row_encoded.clear();
        encoding.encode(samples.row(i).1, &mut row_encoded);
        encoded.extend(targets.iter().map(|&t| row_encoded[t]));
    }
    let svd = x
        .thin_svd()
        .map_err(|e| Error::Internal(format!("least-squares SVD: {e:?}")))?;
    let (u, s, v) = (svd.U(), svd.S(), svd.V());
    let k = s.dim();
    let top = (0..k).map(|i| s[i]).fold(0.0, f64::max);
    let mut w = vec![0.0; (p + 1) * width];
    for i in (0..k).filter(|&i| s[i] > RCOND * top) {
        for c in 0..width {
            // (Uᵀ Y)_{i,c} / σ_i, spread along v_i.
            let uy: f64 = (0..rows.len())
                .map(|r| u[(r, i)] * encoded[r * width + c])
                .sum();
            let coef = uy / s[i];
            for f in 0..=p {
                w[f * width + c] += v[(f, i)] * coef;
            }
        }
    }
    Ok(w)
}

/// Row-major `data` (`dim` columns) standardised column by column with the mean and the
/// deviation over the rows `fit_rows` (deviation 1 where a column is constant there): the
/// standardised data, the means and the deviations.
fn standardise(data: &[f64], dim: usize, fit_rows: &[usize]) -> [Vec<f64>; 3] {
    let n = fit_rows.len() as f64;
    let value = |r: usize, c: usize| data[r * dim + c];
    let mean: Vec<f64> = (0..dim)
        .map(|c| fit_rows.iter().map(|&r| value(r, c)).sum::<f64>() / n)
        .collect();
    let scale: Vec<f64> = (0..dim)
        .map(|c| {
            let var = fit_rows
                .iter()
                .map(|&r| (value(r, c) - mean[c]).powi(2))
                .sum::<f64>()
                / n;
            if var > 1e-24 { var.sqrt() } else { 1.0 }
        })
        .collect();
    let scaled = data
        .chunks_exact(dim)
        .flat_map(|row| {
            row.iter()
                .zip(mean.iter().zip(&scale))
                .map(|(v, (m, s))| (v - m) / s)
        })
        .collect();
    [scaled, mean, scale]
}

/// An MLP regression on standardised data, for [`train`].
struct MlpProblem<'a> {
    net: Mlp,
    inputs: Vec<f64>,
    targets: Vec<f64>,
    dims: (usize, usize),
    splits: (&'a [usize], &'a [usize]),
}

impl Trainable for MlpProblem<'_> {
    fn params(&self) -> Vec<f64> {
        self.net.params().to_vec()
    }

    fn set_params(&mut self, params: &[f64]) {
        self.net.set_params(params);
    }

    fn loss(&self, split: Split, grad: Option<&mut [f64]>) -> f64 {
        let rows = match split {
            Split::Train => self.splits.0,
            Split::Validation => self.splits.1,
        };
        let (di, dt) = self.dims;
        let net = &self.net;
        mean_over_rows(rows, net.params().len(), grad, |chunk, mut g| {
            let mut acts = vec![0.0; net.activations_len()];
            let mut deltas = vec![0.0; net.deltas_len()];
            let mut step = vec![0.0; if g.is_some() { net.params().len() } else { 0 }];
            let mut residual = vec![0.0; dt];
            let mut total = 0.0;
            for &i in chunk {
                let y = net.forward_into(&self.inputs[i * di..(i + 1) * di], &mut acts);
                residual
                    .iter_mut()
                    .zip(y.iter().zip(&self.targets[i * dt..(i + 1) * dt]))
                    .for_each(|(r, (p, t))| *r = p - t);
                total += 0.5 * residual.iter().map(|r| r * r).sum::<f64>();
                if let Some(g) = g.as_deref_mut() {
                    net.backward(&acts, &residual, &mut step, &mut deltas);
                    g.iter_mut().zip(&step).for_each(|(a, b)| *a += b);
                }
            }
            total
        })
    }
}

/// An MLP of `arch` trained on the first split of `splits`, stopping early on the second.
///
/// # Errors
/// A usage error for bad settings or an architecture without units.
pub fn fit_mlp(
    samples: &Samples,
    splits: (&[usize], &[usize]),
    arch: MlpArchitecture,
    encoding: Encoding,
    training: &MlpTraining,
) -> Result<Regressor> {
    if training.max_steps == 0 || training.learning_rate.is_nan() || training.learning_rate <= 0.0 {
        return Err(Error::usage(
            "an MLP fit needs at least one step and a positive step size",
        ));
    }
    if arch.hidden_layers > 0 && arch.width == 0 {
        return Err(Error::usage("hidden layers need at least one unit"));
    }
    let (p, dt) = (samples.inputs_dim, samples.targets_dim);
    let width = encoding.width(dt);
    let mut encoded = Vec::with_capacity(samples.len() * width);
    for i in 0..samples.len() {
        encoding.encode(samples.row(i).1, &mut encoded);
    }
    let [inputs, input_shift, input_scale] = standardise(&samples.inputs, p, splits.0);
    let [targets, output_shift, output_scale] = standardise(&encoded, width, splits.0);
    let mut sizes = vec![p];
    sizes.extend(std::iter::repeat_n(arch.width, arch.hidden_layers));
    sizes.push(width);
    let mut rng = EnvRng::seed_from_u64(training.seed);
    let net = Mlp::glorot(&sizes, Activation::Tanh, &mut rng).map_err(Error::usage)?;
    let mut problem = MlpProblem {
        net,
        inputs,
        targets,
        dims: (p, width),
        splits,
    };
    train(&mut problem, training);
    Ok(Regressor {
        encoding,
        inputs: p,
        targets: dt,
        kind: Kind::Mlp {
            net: problem.net,
            input_shift,
            input_scale,
            output_shift,
            output_scale,
        },
        per_joint: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::noise::standard_normal;

    /// y = B u + c on u ~ N(0, I₃), 2 targets, 40 episodes of 25 rows; `noise` σ added.
    fn linear_samples(noise: f64, seed: u64) -> (Samples, [[f64; 4]; 2]) {
        // Rows: intercept, then coefficients of u₁, u₂, u₃.
        let coef = [[0.5, 1.0, -2.0, 0.25], [-1.0, 0.0, 3.0, 0.5]];
        let mut rng = EnvRng::seed_from_u64(seed);
        let mut s = Samples {
            inputs_dim: 3,
            targets_dim: 2,
            ..Samples::default()
        };
        for e in 0..40 {
            for _ in 0..25 {
                let u: Vec<f64> = (0..3).map(|_| standard_normal(&mut rng)).collect();
                for c in &coef {
                    let y = c[0] + c[1] * u[0] + c[2] * u[1] + c[3] * u[2];
                    s.targets.push(y + noise * standard_normal(&mut rng));
                }
                s.inputs.extend(u);
                s.episode.push(e);
            }
        }
        (s, coef)
    }

    #[test]
    fn least_squares_recovers_known_coefficients_on_noise_free_data() {
        let (s, coef) = linear_samples(0.0, 1);
        let rows: Vec<usize> = (0..s.len()).collect();
        let fit = fit_linear(&s, &rows, Encoding::Raw).unwrap();
        let w = fit.coefficients().unwrap();
        for (t, c) in coef.iter().enumerate() {
            for (f, &truth) in c.iter().enumerate() {
                assert!(
                    (w[f * 2 + t] - truth).abs() < 1e-12,
                    "W[{f}][{t}] = {}",
                    w[f * 2 + t]
                );
            }
        }
        assert!(fit.mse(&s, &rows) < 1e-24);
    }

    /// J = 2 and inputs in two blocks (u₁, u₃ joint 1's; u₂, u₄ joint 2's), with targets
    /// y₁ = 0.5 + 2u₁ − u₃ and y₂ = −1 + 3u₂ + 0.5u₄; where `gait`, joint 2's inputs copy
    /// joint 1's (u₂ = u₁, u₄ = u₃), as one gait's joints move together.
    fn per_joint_samples(gait: bool) -> Samples {
        let mut rng = EnvRng::seed_from_u64(11);
        let mut s = Samples {
            inputs_dim: 4,
            targets_dim: 2,
            ..Samples::default()
        };
        for e in 0..20 {
            for _ in 0..10 {
                let mut u: Vec<f64> = (0..4).map(|_| standard_normal(&mut rng)).collect();
                if gait {
                    (u[1], u[3]) = (u[0], u[2]);
                }
                s.targets
                    .extend([0.5 + 2.0 * u[0] - u[2], -1.0 + 3.0 * u[1] + 0.5 * u[3]]);
                s.inputs.extend(u);
                s.episode.push(e);
            }
        }
        s
    }

    #[test]
    fn per_joint_least_squares_fits_each_joint_on_its_own_inputs() {
        let s = per_joint_samples(false);
        let rows: Vec<usize> = (0..s.len()).collect();
        let fit = fit_per_joint_linear(&s, &rows, Encoding::Raw).unwrap();
        let w = fit.coefficients().unwrap();
        // W's rows: intercept, u₁ … u₄; columns y₁, y₂. The cross terms are exactly 0.
        let truth = [0.5, -1.0, 2.0, 0.0, 0.0, 3.0, -1.0, 0.0, 0.0, 0.5];
        for (i, (a, b)) in w.iter().zip(truth).enumerate() {
            assert!((a - b).abs() < 1e-12, "W[{i}] = {a}, expected {b}");
        }
        assert_eq!([w[3], w[4], w[7], w[8]], [0.0; 4]);
        assert_eq!(fit.free_coefficients(), vec![0, 1, 2, 5, 6, 9]);
        assert_eq!(
            fit_linear(&s, &rows, Encoding::Raw)
                .unwrap()
                .free_coefficients(),
            (0..10).collect::<Vec<_>>()
        );
        // Sine–cosine targets: two columns per joint.
        let sc = fit_per_joint_linear(&s, &rows, Encoding::SinCos).unwrap();
        assert_eq!(
            sc.free_coefficients(),
            vec![0, 1, 2, 3, 4, 5, 10, 11, 12, 13, 18, 19]
        );
        // The classes' counts, before any fit, are those of the fitted maps.
        let count = |m: ModelSpec, e| m.free_coefficient_count(4, 2, e);
        assert_eq!(count(ModelSpec::PerJointLinear, Encoding::Raw), Some(6));
        assert_eq!(count(ModelSpec::PerJointLinear, Encoding::SinCos), Some(12));
        assert_eq!(count(ModelSpec::Linear, Encoding::SinCos), Some(20));
        let mlp: ModelSpec = "mlp:1x4".parse().unwrap();
        assert_eq!(count(mlp, Encoding::Raw), None);
        let mut bad = s.clone();
        bad.inputs_dim = 3;
        let err = fit_per_joint_linear(&bad, &rows, Encoding::Raw).unwrap_err();
        assert!(err.to_string().contains("blocks of its 2 targets"), "{err}");
    }

    /// ŷ(u) from W as the dense sum: the intercept, then every input's row in order.
    fn dense_prediction(w: &[f64], u: &[f64], width: usize) -> Vec<f64> {
        let mut z = w[..width].to_vec();
        for (row, x) in w[width..].chunks_exact(width).zip(u) {
            z.iter_mut().zip(row).for_each(|(a, b)| *a += x * b);
        }
        z
    }

    #[test]
    fn a_per_joint_map_predicts_the_dense_sum_and_keeps_a_cross_term_it_is_given() {
        let s = per_joint_samples(false);
        let rows: Vec<usize> = (0..s.len()).collect();
        let fit = fit_per_joint_linear(&s, &rows, Encoding::Raw).unwrap();
        let w = fit.coefficients().unwrap().to_vec();
        let mut out = [0.0; 2];
        for r in [0, 7, 99] {
            let u = s.row(r).0;
            fit.predict(u, &mut out);
            assert_eq!(out.to_vec(), dense_prediction(&w, u, 2), "row {r}");
        }
        // Refined coefficients that keep the cross terms at 0 keep the map per-joint; a cross
        // term (u₁ in y₂: W's row 1, column 2) is used, not skipped.
        let same = fit.with_coefficients(w.clone()).unwrap();
        assert_eq!(same.free_coefficients(), fit.free_coefficients());
        let mut crossed = w.clone();
        crossed[3] = 1.0;
        let full = fit.with_coefficients(crossed.clone()).unwrap();
        assert_eq!(full.free_coefficients(), (0..10).collect::<Vec<_>>());
        let u = [1.0, -1.0, 0.5, 2.0];
        full.predict(&u, &mut out);
        assert_eq!(out.to_vec(), dense_prediction(&crossed, &u, 2));
        let mut own = [0.0; 2];
        fit.predict(&u, &mut own);
        // y₂ = −1 + 3u₂ + 0.5u₄ = −3, and the cross term adds u₁ = 1.
        assert!((own[1] + 3.0).abs() < 1e-12, "{own:?}");
        assert!(
            out[0] == own[0] && (out[1] - own[1] - 1.0).abs() < 1e-12,
            "{out:?}"
        );
    }

    #[test]
    fn per_joint_least_squares_carries_over_to_a_new_gait_where_a_full_map_does_not() {
        // Fitted where joint 2 moves as joint 1 does, both classes predict the training data
        // exactly; for inputs that break the correlation only the per-joint map is right.
        let s = per_joint_samples(true);
        let rows: Vec<usize> = (0..s.len()).collect();
        let per_joint = fit_per_joint_linear(&s, &rows, Encoding::Raw).unwrap();
        let full = fit_linear(&s, &rows, Encoding::Raw).unwrap();
        assert!(per_joint.mse(&s, &rows) < 1e-24 && full.mse(&s, &rows) < 1e-24);
        let u = [1.0, -1.0, 0.5, 2.0];
        let truth = [0.5 + 2.0 - 0.5, -1.0 - 3.0 + 1.0];
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        per_joint.predict(&u, &mut a);
        full.predict(&u, &mut b);
        assert!((a[0] - truth[0]).abs() < 1e-12 && (a[1] - truth[1]).abs() < 1e-12);
        assert!((b[0] - truth[0]).abs() > 0.5, "{b:?}");
    }

    #[test]
    fn model_names_round_trip() {
        for name in ["linear", "per-joint-linear", "mlp:2x16"] {
            assert_eq!(name.parse::<ModelSpec>().unwrap().to_string(), name);
        }
        let err = "quadratic".parse::<ModelSpec>().unwrap_err().to_string();
        assert!(err.contains("per-joint-linear"), "{err}");
    }

    #[test]
    fn least_squares_handles_duplicated_inputs() {
        // u₃ = u₁ exactly: the minimum-norm solution splits u₁'s coefficient over both and
        // still predicts exactly.
        let (mut s, _) = linear_samples(0.0, 2);
        for r in 0..s.len() {
            s.inputs[r * 3 + 2] = s.inputs[r * 3];
        }
        for r in 0..s.len() {
            let u = &s.inputs[r * 3..r * 3 + 3];
            s.targets[r * 2] = 1.0 + 2.0 * u[0] - u[1];
        }
        let rows: Vec<usize> = (0..s.len()).collect();
        let fit = fit_linear(&s, &rows, Encoding::Raw).unwrap();
        let w = fit.coefficients().unwrap();
        assert!(
            (w[2] - 1.0).abs() < 1e-10 && (w[3 * 2] - 1.0).abs() < 1e-10,
            "{w:?}"
        );
        let mut y = [0.0; 2];
        fit.predict(&[0.3, -0.2, 0.3], &mut y);
        assert!((y[0] - (1.0 + 0.6 + 0.2)).abs() < 1e-10);
    }

    #[test]
    fn sine_cosine_targets_decode_to_the_angle() {
        let mut out = Vec::new();
        Encoding::SinCos.encode(&[0.3, -2.0], &mut out);
        let mut back = [0.0; 2];
        Encoding::SinCos.decode(&out, &mut back);
        assert!((back[0] - 0.3).abs() < 1e-15 && (back[1] + 2.0).abs() < 1e-15);
    }

    #[test]
    fn selection_prefers_the_mlp_on_a_nonlinear_target_and_reports_every_candidate() {
        // y = tanh(2 u₁) u₂ + 0.05 Z: no linear map fits it.
        let (mut s, _) = linear_samples(0.0, 3);
        s.targets_dim = 1;
        let mut rng = EnvRng::seed_from_u64(4);
        s.targets = (0..s.len())
            .map(|r| {
                let u = &s.inputs[r * 3..r * 3 + 3];
                (2.0 * u[0]).tanh() * u[1] + 0.05 * standard_normal(&mut rng)
            })
            .collect();
        let training = MlpTraining {
            max_steps: 600,
            learning_rate: 0.02,
            ..MlpTraining::default()
        };
        let mlp = ModelSpec::Mlp(MlpArchitecture {
            hidden_layers: 1,
            width: 16,
        });
        let chosen = select(&s, &[ModelSpec::Linear, mlp], Encoding::Raw, &training).unwrap();
        assert_eq!(chosen.spec, mlp, "{:?}", chosen.scores);
        assert_eq!(chosen.scores.len(), 2);
        let (lin, net) = (
            chosen.scores[0].validation_mse,
            chosen.scores[1].validation_mse,
        );
        // Noise variance 0.0025: the MLP gets within a few times of it, the line does not.
        assert!(net < 0.05 && lin > 0.3, "linear {lin}, mlp {net}");
        assert!(select(&s, &[], Encoding::Raw, &training).is_err());
    }

    /// What a [`RegressorFile`] documents computes what [`Regressor::predict`] does.
    fn file_prediction(file: &RegressorFile, u: &[f64]) -> Vec<f64> {
        let width = file.encoding.width(file.targets);
        let mut z = vec![0.0; width];
        match &file.model {
            ModelFile::Linear { coefficients } => {
                for (t, zt) in z.iter_mut().enumerate() {
                    *zt = coefficients[t]
                        + (0..file.inputs)
                            .map(|i| u[i] * coefficients[(1 + i) * width + t])
                            .sum::<f64>();
                }
            }
            ModelFile::Mlp {
                activation,
                layers,
                input_shift,
                input_scale,
                output_shift,
                output_scale,
            } => {
                let net = Mlp::from_layers(file.inputs, *activation, layers).unwrap();
                let x: Vec<f64> = (0..file.inputs)
                    .map(|i| (u[i] - input_shift[i]) / input_scale[i])
                    .collect();
                net.forward(&x, &mut z);
                for (t, zt) in z.iter_mut().enumerate() {
                    *zt = *zt * output_scale[t] + output_shift[t];
                }
            }
        }
        let mut y = vec![0.0; file.targets];
        file.encoding.decode(&z, &mut y);
        y
    }

    #[test]
    fn a_model_file_reproduces_the_predictions() {
        let (s, _) = linear_samples(0.1, 5);
        let rows: Vec<usize> = (0..s.len()).collect();
        let training = MlpTraining {
            max_steps: 50,
            ..MlpTraining::default()
        };
        let arch = MlpArchitecture {
            hidden_layers: 2,
            width: 5,
        };
        let (fit, valid) = rows.split_at(800);
        for model in [
            fit_linear(&s, &rows, Encoding::Raw).unwrap(),
            fit_linear(&s, &rows, Encoding::SinCos).unwrap(),
            fit_mlp(&s, (fit, valid), arch, Encoding::Raw, &training).unwrap(),
        ] {
            let file = model.to_file();
            assert_eq!((file.inputs, file.targets), (3, 2));
            for r in [0, 17, 999] {
                let (u, _) = s.row(r);
                let mut want = vec![0.0; 2];
                model.predict(u, &mut want);
                let got = file_prediction(&file, u);
                for (a, b) in got.iter().zip(&want) {
                    assert!((a - b).abs() < 1e-12, "{file:?}: {got:?} vs {want:?}");
                }
            }
        }
    }
}
