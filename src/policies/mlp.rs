//! A small multi-layer perceptron on plain slices: hidden layers with a tanh (or ReLU)
//! activation and a linear output, forward pass and backpropagation of a gradient at the output
//! to the parameters.
//!
//! The policies of Sections 4.5, 5.5.2.4 and 6.5 are networks of this kind (2 × 32 and 2 × 64
//! tanh units, Appendices A and D); zero hidden layers is a linear map with a bias.
//!
//! # Formula
//! With sizes n_0 (input), n_1 … n_{L−1} (hidden), n_L (output), layer l maps
//! h_{l−1} ∈ ℝ^{n_{l−1}} to z_l = W_l h_{l−1} + b_l, h_l = f(z_l) for l < L and y = z_L, with
//! h_0 = x. Given g = ∂J/∂y: δ_L = g, ∂J/∂W_l = δ_l h_{l−1}ᵀ, ∂J/∂b_l = δ_l and
//! δ_{l−1} = (W_lᵀ δ_l) ⊙ f′(z_{l−1}), where f′ = 1 − h² for tanh and 𝟙(h > 0) for ReLU.
//! θ is, layer after layer, W_l row-major (`[i * n_{l−1} + j]` = W_l(i, j)) then b_l.
//! Glorot (Xavier) uniform initialisation: W_l(i, j) ~ U(−r, r), r = √(6 / (n_{l−1} + n_l)),
//! b_l = 0.
//!
//! # Example
//! ```
//! use ripe::policies::mlp::{Activation, Mlp};
//!
//! // One tanh unit: y = 2 tanh(0.5 x) + 1 at x = 0 gives 1.
//! let net = Mlp::new(&[1, 1, 1], Activation::Tanh, vec![0.5, 0.0, 2.0, 1.0])?;
//! let mut y = [0.0];
//! net.forward(&[0.0], &mut y);
//! assert_eq!(y, [1.0]);
//! # Ok::<(), String>(())
//! ```

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::scratch::with_scratch;
use crate::domains::env::EnvRng;

/// The most parameters a network may have (a guard against sizes that would exhaust memory).
pub const MAX_PARAMS: usize = 1 << 26;

/// The nonlinearity of the hidden layers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// tanh, the default (OpenAI Baselines' and rllab's policies).
    #[default]
    Tanh,
    /// max(0, x) (the behavior-policy networks of Appendix D's RIS experiments).
    Relu,
}

impl Activation {
    #[inline(always)]
    fn apply(self, x: &mut [f64]) {
        match self {
            // Branch-free, so the loop runs in vector registers.
            Activation::Tanh => x.iter_mut().for_each(|v| *v = fast_tanh(*v)),
            Activation::Relu => x.iter_mut().for_each(|v| *v = v.max(0.0)),
        }
    }

    /// f′ from the activation's output h.
    #[inline]
    fn derivative_from_output(self, h: f64) -> f64 {
        match self {
            Activation::Tanh => 1.0 - h * h,
            Activation::Relu => f64::from(u8::from(h > 0.0)),
        }
    }
}

/// tanh x as 1 − 2 / (e^{2x} + 1), with e^{2x} from `exp_near` (2x clamped to ±40, where
/// tanh is ±1 in f64): no call into libm and no branch, so a layer's units are computed in
/// vector registers — about three times the speed of libm's `tanh` and `exp` on the MLP
/// policies; within 4e-16 of libm's `tanh` in absolute terms; ±1 at ±∞, NaN at NaN.
#[inline(always)]
pub fn fast_tanh(x: f64) -> f64 {
    1.0 - 2.0 / (exp_near((2.0 * x).clamp(-40.0, 40.0)) + 1.0)
}

/// e^y for |y| ≤ 40 (NaN for NaN), branch-free.
///
/// # Formula
/// Cody & Waite's reduction: n = round(y / ln 2) (by adding and subtracting 1.5·2⁵², whose
/// low mantissa bits then hold n), r = y − n·ln 2 in two parts so that it is exact, |r| ≤
/// ln 2 / 2; e^r by its Taylor series to r¹³ (truncation below 5e-18 relative) by Horner's
/// rule in fused multiply-adds, times 2ⁿ built from the exponent bits.
#[inline(always)]
fn exp_near(y: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵²
    const LN2_HI: f64 = 0.693_147_180_369_123_8; // ln 2 rounded to 32 bits (fdlibm)
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10; // ln 2 − LN2_HI
    let t = y * std::f64::consts::LOG2_E + SHIFT;
    let n = t - SHIFT;
    let r = (y - n * LN2_HI) - n * LN2_LO;
    // 1/k! for k = 13 down to 1.
    const INV_FACT: [f64; 13] = [
        1.0 / 6_227_020_800.0,
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
    ];
    let p = INV_FACT[1..]
        .iter()
        .fold(INV_FACT[0], |acc, &c| acc.mul_add(r, c))
        .mul_add(r, 1.0);
    let n_bits = t.to_bits().wrapping_sub(SHIFT.to_bits());
    p * f64::from_bits(n_bits.wrapping_add(1023) << 52)
}

/// One layer as written in a policy file: `weights[i][j]` from input j to output i, `bias[i]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSpec {
    /// W, one row per output unit.
    pub weights: Vec<Vec<f64>>,
    /// b, one per output unit.
    pub bias: Vec<f64>,
}

/// A validated network: layer sizes, activation and θ.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    activation: Activation,
    params: Vec<f64>,
    /// The weights again, in [`PANEL`]-row panels for the forward pass (see [`affine`]).
    panels: Vec<f64>,
}

/// Output units computed together by [`affine`], four accumulators each: eight units fill two
/// AVX2 registers per accumulator, eight independent chains of fused multiply-adds.
const PANEL: usize = 8;

impl Mlp {
    /// The network of layer `sizes` (input, hidden…, output) with parameters `params` in the
    /// layout of the module docs.
    ///
    /// # Errors
    /// A description of fewer than two sizes, a zero size, too many parameters, a parameter
    /// count that does not match the sizes, or a non-finite parameter.
    pub fn new(sizes: &[usize], activation: Activation, params: Vec<f64>) -> Result<Self, String> {
        let n = Mlp::count_params(sizes)?;
        if params.len() != n {
            return Err(format!(
                "a network of sizes {sizes:?} has {n} parameters, {} were given",
                params.len()
            ));
        }
        if let Some(i) = params.iter().position(|x| !x.is_finite()) {
            return Err(format!("parameter {i} = {} is not finite", params[i]));
        }
        let mut net = Mlp {
            sizes: sizes.to_vec(),
            activation,
            params,
            panels: Vec::new(),
        };
        net.refresh_panels();
        Ok(net)
    }

    /// Rebuilds `panels` from θ: per layer, each group of [`PANEL`] consecutive weight rows
    /// interleaved column by column (`[j * PANEL + r]` = W_l(i₀ + r, j)); rows past the last
    /// whole group are read from θ directly.
    fn refresh_panels(&mut self) {
        self.panels.clear();
        let mut p_off = 0;
        for w in self.sizes.windows(2) {
            let (nin, nout) = (w[0], w[1]);
            let weights = &self.params[p_off..p_off + nin * nout];
            for group in weights.chunks_exact(nin * PANEL) {
                self.panels
                    .extend((0..nin * PANEL).map(|k| group[(k % PANEL) * nin + k / PANEL]));
            }
            p_off += nin * nout + nout;
        }
    }

    /// The network of layer `sizes` with Glorot-uniform weights drawn from `rng` and zero biases.
    ///
    /// # Errors
    /// As [`Mlp::new`], for the sizes.
    pub fn glorot(
        sizes: &[usize],
        activation: Activation,
        rng: &mut EnvRng,
    ) -> Result<Self, String> {
        let n = Mlp::count_params(sizes)?;
        let mut params = Vec::with_capacity(n);
        for w in sizes.windows(2) {
            let (nin, nout) = (w[0], w[1]);
            let r = (6.0 / (nin + nout) as f64).sqrt();
            params.extend((0..nin * nout).map(|_| r * (2.0 * rng.random::<f64>() - 1.0)));
            params.extend(std::iter::repeat_n(0.0, nout));
        }
        Mlp::new(sizes, activation, params)
    }

    /// The network of `layers` on inputs of length `input_dim`.
    ///
    /// # Errors
    /// A description of no layers, a layer whose rows do not match the previous layer's
    /// outputs, a bias of another length than its weight rows, or a non-finite parameter.
    pub fn from_layers(
        input_dim: usize,
        activation: Activation,
        layers: &[LayerSpec],
    ) -> Result<Self, String> {
        if layers.is_empty() {
            return Err("the network has no layers (a linear output layer is needed)".into());
        }
        let mut sizes = vec![input_dim];
        let mut params = Vec::new();
        for (l, layer) in layers.iter().enumerate() {
            let nin = sizes[l];
            if let Some(i) = layer.weights.iter().position(|row| row.len() != nin) {
                return Err(format!(
                    "layers[{l}].weights[{i}] has {} entries, the layer's input has {nin}",
                    layer.weights[i].len()
                ));
            }
            if layer.bias.len() != layer.weights.len() {
                return Err(format!(
                    "layers[{l}] has {} weight rows but {} biases",
                    layer.weights.len(),
                    layer.bias.len()
                ));
            }
            sizes.push(layer.weights.len());
            Mlp::count_params(&sizes)?;
            params.extend(layer.weights.iter().flatten());
            params.extend_from_slice(&layer.bias);
        }
        Mlp::new(&sizes, activation, params)
    }

    /// The layers as written in a policy file.
    pub fn to_layers(&self) -> Vec<LayerSpec> {
        let mut rest = &self.params[..];
        self.sizes
            .windows(2)
            .map(|w| {
                let (nin, nout) = (w[0], w[1]);
                let (weights, tail) = rest.split_at(nin * nout);
                let (bias, tail) = tail.split_at(nout);
                rest = tail;
                LayerSpec {
                    weights: weights.chunks(nin).map(<[f64]>::to_vec).collect(),
                    bias: bias.to_vec(),
                }
            })
            .collect()
    }

    fn count_params(sizes: &[usize]) -> Result<usize, String> {
        if sizes.len() < 2 {
            return Err(format!(
                "a network needs an input and an output size, got {sizes:?}"
            ));
        }
        if sizes.contains(&0) {
            return Err(format!("layer sizes {sizes:?} include 0"));
        }
        sizes
            .windows(2)
            .try_fold(0usize, |acc, w| {
                acc.checked_add(w[1].checked_mul(w[0])?.checked_add(w[1])?)
            })
            .filter(|&n| n <= MAX_PARAMS)
            .ok_or_else(|| {
                format!("a network of sizes {sizes:?} has more than {MAX_PARAMS} parameters")
            })
    }

    /// Layer sizes: input, hidden…, output.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// The sizes of the hidden layers.
    pub fn hidden(&self) -> &[usize] {
        &self.sizes[1..self.sizes.len() - 1]
    }

    /// n_0.
    pub fn input_dim(&self) -> usize {
        self.sizes[0]
    }

    /// n_L.
    pub fn output_dim(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// f.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// θ.
    pub fn params(&self) -> &[f64] {
        &self.params
    }

    /// Replaces θ (`params.len() == self.params().len()`).
    pub fn set_params(&mut self, params: &[f64]) {
        self.params.copy_from_slice(params);
        self.refresh_panels();
    }

    /// Length of the activation buffer of [`Mlp::forward_into`]: Σ_l n_l.
    pub fn activations_len(&self) -> usize {
        self.sizes.iter().sum()
    }

    /// Length of the buffer [`Mlp::backward`] works in: 2 max_l n_l.
    pub fn deltas_len(&self) -> usize {
        2 * self.sizes.iter().copied().max().unwrap_or(0)
    }

    /// y = net(x) into `out` (`x.len() == input_dim()`, `out.len() == output_dim()`).
    pub fn forward(&self, x: &[f64], out: &mut [f64]) {
        with_scratch(self.activations_len(), |acts| {
            let y = self.forward_into(x, acts);
            out.copy_from_slice(y);
        });
    }

    /// The forward pass keeping every layer's output in `acts` (`activations_len()` long:
    /// x, h_1, …, h_{L−1}, y); returns y, the tail of `acts`.
    ///
    /// Every multiply-add is fused (`f64::mul_add`: one rounding), which gives the same bits on
    /// every machine. On x86-64 with AVX2 and FMA the code runs in 256-bit registers with
    /// the FMA instructions, the same operations in the same order; elsewhere `mul_add` is the
    /// platform's fused multiply-add (an instruction on aarch64, a libm call on x86-64 CPUs
    /// without FMA, which are slow but give the same bits).
    pub fn forward_into<'a>(&self, x: &[f64], acts: &'a mut [f64]) -> &'a [f64] {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA, checked just above.
            unsafe { self.forward_avx2(x, acts) };
        } else {
            self.forward_layers(x, acts);
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.forward_layers(x, acts);
        let end = self.activations_len();
        &acts[end - self.output_dim()..end]
    }

    /// [`Mlp::forward_layers`] compiled for AVX2 and FMA.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn forward_avx2(&self, x: &[f64], acts: &mut [f64]) {
        self.forward_layers(x, acts);
    }

    /// The layers of the forward pass, into `acts`.
    #[inline(always)]
    fn forward_layers(&self, x: &[f64], acts: &mut [f64]) {
        let layers = self.sizes.len() - 1;
        acts[..self.sizes[0]].copy_from_slice(x);
        let (mut in_off, mut p_off, mut panel_off) = (0, 0, 0);
        for l in 0..layers {
            let (nin, nout) = (self.sizes[l], self.sizes[l + 1]);
            let (before, after) = acts.split_at_mut(in_off + nin);
            let input = &before[in_off..];
            let output = &mut after[..nout];
            let (w, rest) = self.params[p_off..].split_at(nin * nout);
            let grouped = nout / PANEL * PANEL;
            let panels = &self.panels[panel_off..panel_off + nin * grouped];
            affine(panels, &rest[..nout], input, &mut output[..grouped]);
            for ((o, row), &b) in output[grouped..]
                .iter_mut()
                .zip(w[nin * grouped..].chunks_exact(nin))
                .zip(&rest[grouped..nout])
            {
                *o = b + fused_dot(row, input);
            }
            if l + 1 < layers {
                self.activation.apply(output);
            }
            in_off += nin;
            p_off += nin * nout + nout;
            panel_off += nin * grouped;
        }
    }

    /// The forward pass of many inputs at once: `x` holds them row-major (`input_dim()` each),
    /// `out` receives the outputs row-major (`output_dim()` each). Each layer is one matrix
    /// product H_{l−1} W_lᵀ (faer's, on this thread), then the bias and the activation: the
    /// function of [`Mlp::forward`], its sums in another order (so equal up to rounding), and
    /// far faster over many rows.
    pub fn forward_rows(&self, x: &[f64], out: &mut [f64]) {
        let rows = x.len() / self.input_dim();
        let layers = self.sizes.len() - 1;
        let mut input = x.to_vec();
        let mut p_off = 0;
        for l in 0..layers {
            let (nin, nout) = (self.sizes[l], self.sizes[l + 1]);
            let (w, rest) = self.params[p_off..].split_at(nin * nout);
            let mut output = vec![0.0; rows * nout];
            // W_l is row-major nout × nin, so W_lᵀ is the same slice read column-major.
            matmul(
                MatMut::from_row_major_slice_mut(&mut output, rows, nout),
                Accum::Replace,
                MatRef::from_row_major_slice(&input, rows, nin),
                MatRef::from_column_major_slice(w, nin, nout),
                1.0,
                Par::Seq,
            );
            self.bias_activation(&mut output, &rest[..nout], l + 1 < layers);
            input = output;
            p_off += nin * nout + nout;
        }
        out.copy_from_slice(&input);
    }

    /// Adds `bias` to every row of `output` and, when `activate`, applies the activation,
    /// compiled for AVX-512F or AVX2 (with FMA, which tanh's polynomial uses) where the CPU has
    /// them (the activation is most of a batched pass; the same operations either way, so the
    /// same bits).
    fn bias_activation(&self, output: &mut [f64], bias: &[f64], activate: bool) {
        #[inline(always)]
        fn run(activation: Activation, output: &mut [f64], bias: &[f64], activate: bool) {
            for row in output.chunks_exact_mut(bias.len()) {
                row.iter_mut().zip(bias).for_each(|(o, b)| *o += b);
                if activate {
                    activation.apply(row);
                }
            }
        }
        // `run` compiled for one instruction set.
        macro_rules! compiled_for {
            ($name:ident, $feature:literal) => {
                #[cfg(target_arch = "x86_64")]
                #[target_feature(enable = $feature)]
                unsafe fn $name(a: Activation, output: &mut [f64], bias: &[f64], activate: bool) {
                    run(a, output, bias, activate);
                }
            };
        }
        compiled_for!(run_avx2, "avx2,fma");
        compiled_for!(run_avx512, "avx512f,fma");
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX-512F and FMA, checked just above.
            unsafe { run_avx512(self.activation, output, bias, activate) };
            return;
        } else if std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA, checked just above.
            unsafe { run_avx2(self.activation, output, bias, activate) };
            return;
        }
        run(self.activation, output, bias, activate);
    }

    /// Backpropagates `grad_output` = ∂J/∂y through the network whose forward pass left `acts`,
    /// writing ∂J/∂θ into `grad` (`grad.len() == params().len()`); `deltas` is a work buffer of
    /// `deltas_len()`.
    pub fn backward(
        &self,
        acts: &[f64],
        grad_output: &[f64],
        grad: &mut [f64],
        deltas: &mut [f64],
    ) {
        let width = deltas.len() / 2;
        let (mut cur, mut prev) = deltas.split_at_mut(width);
        let n_out = self.output_dim();
        cur[..n_out].copy_from_slice(grad_output);
        let mut out_off = acts.len() - n_out;
        let mut p_end = self.params.len();
        for l in (0..self.sizes.len() - 1).rev() {
            let (nin, nout) = (self.sizes[l], self.sizes[l + 1]);
            let in_off = out_off - nin;
            let input = &acts[in_off..out_off];
            let p_off = p_end - (nin * nout + nout);
            let (gw, gb) = grad[p_off..p_end].split_at_mut(nin * nout);
            let delta = &cur[..nout];
            for (row, &d) in gw.chunks_exact_mut(nin).zip(delta) {
                for (g, &h) in row.iter_mut().zip(input) {
                    *g = d * h;
                }
            }
            gb.copy_from_slice(delta);
            if l > 0 {
                // δ_{l−1} = (W_lᵀ δ_l) ⊙ f′.
                let w = &self.params[p_off..p_off + nin * nout];
                let back = &mut prev[..nin];
                back.fill(0.0);
                for (row, &d) in w.chunks_exact(nin).zip(delta) {
                    for (b, &wij) in back.iter_mut().zip(row) {
                        *b += wij * d;
                    }
                }
                for (b, &h) in back.iter_mut().zip(input) {
                    *b *= self.activation.derivative_from_output(h);
                }
                std::mem::swap(&mut cur, &mut prev);
            }
            out_off = in_off;
            p_end = p_off;
        }
    }
}

/// `out[i] = bias[i] + fused_dot(W_i, x)` for the rows in `panels` (`out.len()` a multiple of
/// [`PANEL`], `panels` as [`Mlp::refresh_panels`] lays them out), with the very operations of
/// [`fused_dot`] (four accumulators over j mod 4, then the tail), so every output has the same
/// bits wherever its row sits; [`PANEL`] rows at a time, so they run in vector registers.
#[inline(always)]
fn affine(panels: &[f64], bias: &[f64], x: &[f64], out: &mut [f64]) {
    let nin = x.len();
    let body = nin / 4 * 4;
    for ((panel, out), bias) in panels
        .chunks_exact(nin * PANEL)
        .zip(out.chunks_exact_mut(PANEL))
        .zip(bias.chunks_exact(PANEL))
    {
        let (head, tail_cols) = panel.split_at(body * PANEL);
        let mut acc = [[0.0; PANEL]; 4];
        for (cols, xs) in head.chunks_exact(4 * PANEL).zip(x.chunks_exact(4)) {
            for (k, (acc, col)) in acc.iter_mut().zip(cols.chunks_exact(PANEL)).enumerate() {
                for (a, &w) in acc.iter_mut().zip(col) {
                    *a = w.mul_add(xs[k], *a);
                }
            }
        }
        let mut tail = [0.0; PANEL];
        for (col, &xj) in tail_cols.chunks_exact(PANEL).zip(&x[body..]) {
            for (t, &w) in tail.iter_mut().zip(col) {
                *t = w.mul_add(xj, *t);
            }
        }
        for r in 0..PANEL {
            out[r] = bias[r] + ((acc[0][r] + acc[1][r]) + (acc[2][r] + acc[3][r]) + tail[r]);
        }
    }
}

/// Σ_j w_j x_j with four accumulators over j mod 4 and one for the tail, each step a fused
/// multiply-add (one rounding), then ((a₀ + a₁) + (a₂ + a₃)) + tail.
#[inline(always)]
fn fused_dot(w: &[f64], x: &[f64]) -> f64 {
    let body = x.len() / 4 * 4;
    let mut acc = [0.0; 4];
    for (ws, xs) in w[..body].chunks_exact(4).zip(x.chunks_exact(4)) {
        for ((a, &wj), &xj) in acc.iter_mut().zip(ws).zip(xs) {
            *a = wj.mul_add(xj, *a);
        }
    }
    let tail = w[body..]
        .iter()
        .zip(&x[body..])
        .fold(0.0, |t, (&wj, &xj)| wj.mul_add(xj, t));
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::policies::test_support::random_vec;

    /// Many rows at once give the outputs of one row at a time, up to rounding.
    #[test]
    fn forward_rows_equals_forward() {
        let mut rng = crate::domains::env::EnvRng::seed_from_u64(8);
        for sizes in [vec![6, 32, 32, 1], vec![4, 5, 3], vec![3, 2]] {
            let net = Mlp::glorot(&sizes, Activation::Tanh, &mut rng).unwrap();
            let (nin, nout, rows) = (sizes[0], *sizes.last().unwrap(), 37);
            let x = random_vec(&mut rng, rows * nin, 3.0);
            let mut batched = vec![0.0; rows * nout];
            net.forward_rows(&x, &mut batched);
            let mut one = vec![0.0; nout];
            for (xi, got) in x.chunks_exact(nin).zip(batched.chunks_exact(nout)) {
                net.forward(xi, &mut one);
                for (g, w) in got.iter().zip(&one) {
                    assert!(
                        (g - w).abs() <= 1e-13 * (1.0 + w.abs()),
                        "{sizes:?}: {g} vs {w}"
                    );
                }
            }
        }
    }

    /// J(θ) = c·net_θ(x): its gradient by backprop against central differences.
    fn check_backprop(net: &mut Mlp, x: &[f64], c: &[f64]) {
        let j = |net: &Mlp| {
            let mut y = vec![0.0; net.output_dim()];
            net.forward(x, &mut y);
            fused_dot(&y, c)
        };
        let mut acts = vec![0.0; net.activations_len()];
        let mut deltas = vec![0.0; net.deltas_len()];
        let mut grad = vec![0.0; net.params().len()];
        net.forward_into(x, &mut acts);
        net.backward(&acts, c, &mut grad, &mut deltas);
        let theta = net.params().to_vec();
        let h = 1e-6;
        for k in 0..theta.len() {
            let mut t = theta.clone();
            t[k] = theta[k] + h;
            net.set_params(&t);
            let up = j(net);
            t[k] = theta[k] - h;
            net.set_params(&t);
            let down = j(net);
            let numeric = (up - down) / (2.0 * h);
            assert!(
                (numeric - grad[k]).abs() < 1e-8 * (1.0 + grad[k].abs()),
                "θ[{k}]: {numeric} vs {}",
                grad[k]
            );
        }
        net.set_params(&theta);
    }

    #[test]
    fn backprop_matches_finite_differences() {
        let mut rng = EnvRng::seed_from_u64(21);
        for (sizes, activation) in [
            (vec![3, 2], Activation::Tanh),
            (vec![3, 5, 2], Activation::Tanh),
            (vec![4, 6, 5, 3], Activation::Tanh),
            (vec![2, 4, 4, 1], Activation::Relu),
        ] {
            let mut net = Mlp::glorot(&sizes, activation, &mut rng).unwrap();
            // Nonzero biases too.
            let theta = random_vec(&mut rng, net.params().len(), 0.8);
            net.set_params(&theta);
            let x = random_vec(&mut rng, sizes[0], 1.0);
            let c = random_vec(&mut rng, *sizes.last().unwrap(), 1.0);
            check_backprop(&mut net, &x, &c);
        }
    }

    #[test]
    fn fast_tanh_is_tanh() {
        let worst = (-400_000..=400_000)
            .map(|i| f64::from(i) * 5e-5)
            .map(|x| (fast_tanh(x) - x.tanh()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 4e-16, "{worst:e}");
        assert_eq!(fast_tanh(1e6), 1.0);
        assert_eq!(fast_tanh(-1e6), -1.0);
        assert_eq!(fast_tanh(f64::INFINITY), 1.0);
        assert!(fast_tanh(f64::NAN).is_nan());
    }

    #[test]
    fn exp_near_is_exp() {
        let worst = (-800_000..=800_000)
            .map(|i| f64::from(i) * 5e-5)
            .map(|y| ((exp_near(y) - y.exp()) / y.exp()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 5e-16, "{worst:e}");
        assert_eq!(exp_near(0.0), 1.0);
        assert!(exp_near(f64::NAN).is_nan());
    }

    /// The fused multiply-adds give the same bits in vector registers as one at a time, and a
    /// unit's output does not depend on whether its row falls in a panel or after the last.
    #[test]
    fn forward_bits_do_not_depend_on_the_code_path_or_the_row() {
        let mut rng = crate::domains::env::EnvRng::seed_from_u64(3);
        let net = Mlp::glorot(&[7, 33, 6, 5], Activation::Tanh, &mut rng).unwrap();
        let mut acts = vec![0.0; net.activations_len()];
        let mut plain = vec![0.0; net.activations_len()];
        for _ in 0..50 {
            let x = random_vec(&mut rng, 7, 2.0);
            net.forward_into(&x, &mut acts);
            net.forward_layers(&x, &mut plain);
            assert_eq!(acts, plain);
        }
        // One layer of PANEL + 1 rows: the last lies after the panel; rotated, it is row 0.
        let (nin, nout) = (7, PANEL + 1);
        let params = random_vec(&mut rng, nin * nout + nout, 1.0);
        let rotated: Vec<f64> = (0..nout)
            .flat_map(|i| params[((i + PANEL) % nout) * nin..][..nin].to_vec())
            .chain((0..nout).map(|i| params[nin * nout + (i + PANEL) % nout]))
            .collect();
        let a = Mlp::new(&[nin, nout], Activation::Tanh, params).unwrap();
        let b = Mlp::new(&[nin, nout], Activation::Tanh, rotated).unwrap();
        let (mut ya, mut yb) = (vec![0.0; nout], vec![0.0; nout]);
        for _ in 0..50 {
            let x = random_vec(&mut rng, nin, 2.0);
            a.forward(&x, &mut ya);
            b.forward(&x, &mut yb);
            for i in 0..nout {
                assert_eq!(ya[(i + PANEL) % nout].to_bits(), yb[i].to_bits());
            }
        }
    }

    #[test]
    fn forward_matches_hand_computation() {
        // 2 → 2 tanh → 1: h = tanh(W_1 x + b_1), y = W_2 h + b_2.
        // W_1 = [[1, −1], [0.5, 0]], b_1 = [0, 0.25], W_2 = [[2, −3]], b_2 = [0.5]; x = (1, 2):
        // h = (tanh(−1), tanh(0.75)), y = 2 tanh(−1) − 3 tanh(0.75) + 0.5.
        let net = Mlp::new(
            &[2, 2, 1],
            Activation::Tanh,
            vec![1.0, -1.0, 0.5, 0.0, 0.0, 0.25, 2.0, -3.0, 0.5],
        )
        .unwrap();
        let mut y = [0.0];
        net.forward(&[1.0, 2.0], &mut y);
        let expected = 2.0 * (-1f64).tanh() - 3.0 * 0.75f64.tanh() + 0.5;
        assert!((y[0] - expected).abs() < 4e-15);
        let relu = Mlp::new(&[2, 2, 1], Activation::Relu, net.params().to_vec()).unwrap();
        relu.forward(&[1.0, 2.0], &mut y);
        // h = (max(0, −1), max(0, 0.75)) = (0, 0.75): y = −2.25 + 0.5.
        assert!((y[0] + 1.75).abs() < 1e-15);
    }

    #[test]
    fn glorot_is_seeded_and_bounded() {
        let a = Mlp::glorot(
            &[11, 64, 64, 3],
            Activation::Tanh,
            &mut EnvRng::seed_from_u64(5),
        )
        .unwrap();
        let b = Mlp::glorot(
            &[11, 64, 64, 3],
            Activation::Tanh,
            &mut EnvRng::seed_from_u64(5),
        )
        .unwrap();
        let c = Mlp::glorot(
            &[11, 64, 64, 3],
            Activation::Tanh,
            &mut EnvRng::seed_from_u64(6),
        )
        .unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.params().len(), 11 * 64 + 64 + 64 * 64 + 64 + 64 * 3 + 3);
        let layers = a.to_layers();
        let r = (6.0f64 / (11.0 + 64.0)).sqrt();
        assert!(layers[0].weights.iter().flatten().all(|w| w.abs() <= r));
        // Uniform on (−r, r): variance r²/3.
        let w: Vec<f64> = layers[1].weights.iter().flatten().copied().collect();
        let var = w.iter().map(|x| x * x).sum::<f64>() / w.len() as f64;
        let r1 = (6.0f64 / 128.0).sqrt();
        assert!((var - r1 * r1 / 3.0).abs() < 0.05 * r1 * r1, "{var}");
        assert!(layers.iter().all(|l| l.bias.iter().all(|&b| b == 0.0)));
        assert_eq!(a.hidden(), &[64, 64]);
    }

    #[test]
    fn layers_round_trip_and_are_checked() {
        let net = Mlp::glorot(&[3, 4, 2], Activation::Tanh, &mut EnvRng::seed_from_u64(1)).unwrap();
        let back = Mlp::from_layers(3, Activation::Tanh, &net.to_layers()).unwrap();
        assert_eq!(back, net);
        let mut bad = net.to_layers();
        bad[1].bias.pop();
        assert!(Mlp::from_layers(3, Activation::Tanh, &bad).is_err());
        assert!(Mlp::from_layers(2, Activation::Tanh, &net.to_layers()).is_err());
        assert!(Mlp::from_layers(3, Activation::Tanh, &[]).is_err());
        assert!(Mlp::new(&[3], Activation::Tanh, vec![]).is_err());
        assert!(Mlp::new(&[3, 0, 1], Activation::Tanh, vec![]).is_err());
        assert!(Mlp::new(&[1, 1], Activation::Tanh, vec![0.0]).is_err());
        assert!(Mlp::new(&[1, 1], Activation::Tanh, vec![0.0, f64::NAN]).is_err());
        assert!(Mlp::new(&[1 << 20, 1 << 20], Activation::Tanh, vec![]).is_err());
    }
}
