//! Open-loop fitting of GAT's forward model f: its coefficients chosen so that f, run on its
//! own predictions from an episode's start, follows the real episode.
//!
//! Least squares fits f one step at a time, on windows of *measured* positions. In the
//! grounded simulator f is never fed measured positions: the simulator's joints follow f's
//! predictions step after step, so a one-step error of 10⁻⁴ rad that always leans the same way
//! moves where the joint settles by centimetres of arc over a 200-step episode. On the Arm
//! Control task, with `real`'s delayed, rate-limited and soft shoulders, a one-step f fitted
//! on π₀'s data puts a constant target's settled angle 0.05–0.2 rad from real's (README,
//! `ripe gat`).
//!
//! # Formula
//! Output-error identification (Ljung, *System Identification*, 2nd ed., 1999, Section 4.2):
//! with the windows of [`super::history`], x̂_0 = x_0 and
//! x̂_{t+1} = x̂_t + f_W(ŵ_t, a_t), where ŵ_t holds x̂_t, …, x̂_{t−k+1} and the logged commands,
//! minimise L(W) = Σ_e Σ_t ‖x̂_{t+1} − x_{t+1}‖² over the linear map's coefficients W (a
//! per-joint map's free ones, [`Regressor::free_coefficients`]; the others stay 0) by
//! Levenberg–Marquardt (Marquardt 1963: steps δ solving (JᵀJ + λ diag JᵀJ) δ = −Jᵀr, λ
//! lowered ×3 after a step that lowers L and raised ×4 until one does), from the
//! least-squares W, with a forward-difference Jacobian J of the residuals r. A prediction
//! that diverges counts as a residual of [`DIVERGED`] rad, so a step into an unstable W is
//! refused. The refined W is kept only where it lowers the open-loop error of the held-out
//! episodes.

use rayon::prelude::*;
use serde::Serialize;

use super::history::{History, JointLog};
use super::regressor::Regressor;
use crate::error::{Error, Result};
use crate::ris::linear::{cholesky_solve, cholesky_with_ridge};

/// The most coefficients an open-loop fit takes: the Jacobian costs one pass over the log per
/// coefficient (the arm's f at k = 6 has 50; a walk's has thousands).
pub const MAX_COEFFICIENTS: usize = 400;
/// Levenberg–Marquardt iterations at most.
pub const MAX_ITERATIONS: usize = 40;
/// The residual (rad) that a diverged or non-finite prediction counts as.
pub const DIVERGED: f64 = 10.0;

/// How f is fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ForwardFit {
    /// Least squares on one-step changes (Section 7.4.1.1).
    #[default]
    OneStep,
    /// Least squares, then refined on the open-loop error (module docs); a linear f only
    /// ([`crate::grounding::Grounding::fit`] keeps an MLP as trained).
    OpenLoop,
}

impl std::fmt::Display for ForwardFit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ForwardFit::OneStep => "one-step",
            ForwardFit::OpenLoop => "open-loop",
        })
    }
}

impl std::str::FromStr for ForwardFit {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "one-step" => Ok(ForwardFit::OneStep),
            "open-loop" => Ok(ForwardFit::OpenLoop),
            _ => Err(Error::usage(format!(
                "unknown forward fit {s:?}: expected one-step or open-loop"
            ))),
        }
    }
}

/// What an open-loop fit did: the open-loop RMS error (rad per joint and step) of the
/// least-squares f and of the refined one, on the training and the held-out episodes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OpenLoopScore {
    /// The least-squares f on the training episodes.
    pub one_step_train_rms: f64,
    /// The least-squares f on the held-out episodes.
    pub one_step_validation_rms: f64,
    /// The refined f on the training episodes.
    pub open_loop_train_rms: f64,
    /// The refined f on the held-out episodes.
    pub open_loop_validation_rms: f64,
    /// Levenberg–Marquardt iterations taken.
    pub iterations: usize,
    /// Whether the refined f was kept (it lowered the held-out error).
    pub kept: bool,
}

/// The residuals x̂_{t+1} − x_{t+1} of `model` run open loop on `episodes` of `log` with a
/// history of `k` steps, episode after episode, into `out`.
fn residuals(model: &Regressor, log: &JointLog, episodes: &[usize], k: usize, out: &mut Vec<f64>) {
    let j = log.joints();
    out.clear();
    let (mut change, mut next) = (vec![0.0; j], vec![0.0; j]);
    let mut input = Vec::with_capacity(2 * k * j);
    for &e in episodes {
        let (positions, commands) = log.episode(e);
        let mut history = History::new(&positions[..j], k).expect("k ≥ 1 and J ≥ 1");
        for (t, a) in commands.chunks_exact(j).enumerate() {
            input.clear();
            input.extend_from_slice(history.window());
            input.extend_from_slice(a);
            model.predict(&input, &mut change);
            let measured = &positions[(t + 1) * j..(t + 2) * j];
            for i in 0..j {
                next[i] = history.position()[i] + change[i];
                let r = next[i] - measured[i];
                out.push(if r.is_finite() {
                    r.clamp(-DIVERGED, DIVERGED)
                } else {
                    DIVERGED
                });
            }
            if !next.iter().all(|x| x.is_finite()) {
                next.copy_from_slice(measured);
            }
            history.advance(a, &next);
        }
    }
}

fn sum_of_squares(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// The open-loop RMS error of `model` on `episodes` of `log` (module docs), rad.
pub fn open_loop_rms(model: &Regressor, log: &JointLog, episodes: &[usize], k: usize) -> f64 {
    let mut r = Vec::new();
    residuals(model, log, episodes, k, &mut r);
    (sum_of_squares(&r) / r.len().max(1) as f64).sqrt()
}

/// `model` (a linear f fitted by least squares) refined on the open-loop error of the
/// `train` episodes of `log`, and kept where that lowers the error of the `validation` ones
/// (module docs).
///
/// # Errors
/// A usage error for an MLP f, or one of more than [`MAX_COEFFICIENTS`] coefficients.
pub fn refine(
    model: &Regressor,
    log: &JointLog,
    (train, validation): (&[usize], &[usize]),
    k: usize,
) -> Result<(Regressor, OpenLoopScore)> {
    let Some(start) = model.coefficients() else {
        return Err(Error::usage(
            "an open-loop fit refines a linear forward model: use --models linear",
        ));
    };
    // The coefficients the model's class lets differ from 0; the others stay 0.
    let free = model.free_coefficients();
    let n = free.len();
    if n > MAX_COEFFICIENTS {
        return Err(Error::usage(format!(
            "an open-loop fit takes at most {MAX_COEFFICIENTS} coefficients (one pass over the log each per iteration); this forward model has {n} free: fewer joints or a shorter history"
        )));
    }
    let with = |w: &[f64]| {
        model
            .with_coefficients(w.to_vec())
            .expect("a linear model, of the same shape")
    };
    let mut w = start.to_vec();
    let mut r = Vec::new();
    residuals(model, log, train, k, &mut r);
    let mut cost = sum_of_squares(&r);
    let one_step_train_rms = (cost / r.len().max(1) as f64).sqrt();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut trial = Vec::new();
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let m = r.len();
        // J column by column, in parallel; each column is computed alone, so J does not
        // depend on the thread count.
        let columns: Vec<Vec<f64>> = free
            .par_iter()
            .map(|&p| {
                let h = 1e-6 * w[p].abs().max(1e-2);
                let mut wp = w.clone();
                wp[p] += h;
                let mut rp = Vec::with_capacity(m);
                residuals(&with(&wp), log, train, k, &mut rp);
                rp.iter().zip(&r).map(|(a, b)| (a - b) / h).collect()
            })
            .collect();
        let mut jtj = vec![0.0; n * n];
        let mut jtr = vec![0.0; n];
        for a in 0..n {
            jtr[a] = columns[a].iter().zip(&r).map(|(x, y)| x * y).sum();
            for b in 0..=a {
                let v: f64 = columns[a].iter().zip(&columns[b]).map(|(x, y)| x * y).sum();
                jtj[a * n + b] = v;
                jtj[b * n + a] = v;
            }
        }
        let improved = loop {
            let mut damped = jtj.clone();
            for d in 0..n {
                damped[d * n + d] += lambda * jtj[d * n + d].max(f64::MIN_POSITIVE);
            }
            let l = cholesky_with_ridge(&damped, n);
            let step = cholesky_solve(&l, n, &jtr);
            let mut candidate = w.clone();
            for (&p, s) in free.iter().zip(&step) {
                candidate[p] -= s;
            }
            residuals(&with(&candidate), log, train, k, &mut trial);
            let c = sum_of_squares(&trial);
            if c < cost {
                let gain = (cost - c) / cost.max(f64::MIN_POSITIVE);
                w = candidate;
                std::mem::swap(&mut r, &mut trial);
                cost = c;
                lambda = (lambda / 3.0).max(1e-12);
                break gain > 1e-9;
            }
            lambda *= 4.0;
            if lambda > 1e12 {
                break false;
            }
        };
        if !improved {
            break;
        }
    }
    let refined = with(&w);
    let one_step_validation_rms = open_loop_rms(model, log, validation, k);
    let open_loop_validation_rms = open_loop_rms(&refined, log, validation, k);
    let kept = open_loop_validation_rms < one_step_validation_rms;
    let score = OpenLoopScore {
        one_step_train_rms,
        one_step_validation_rms,
        open_loop_train_rms: (cost / r.len().max(1) as f64).sqrt(),
        open_loop_validation_rms,
        iterations,
        kept,
    };
    Ok((if kept { refined } else { model.clone() }, score))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grounding::history::{Direction, samples};
    use crate::grounding::regressor::{Encoding, fit_linear};

    /// A joint that moves toward its command by a fifth of the gap each step (linear, so a
    /// k = 1 model can be exact), read by an encoder of noise `noise` rad; commands switch
    /// between levels every 15 steps.
    fn first_order(noise: f64, episodes: usize) -> JointLog {
        use crate::domains::noise::standard_normal;
        use rand::SeedableRng;
        let mut rng = crate::domains::env::EnvRng::seed_from_u64(7);
        let mut log = JointLog::new(1);
        for e in 0..episodes {
            let (mut x, mut read, mut commands) = (1.0, Vec::new(), Vec::new());
            read.push(x + noise * standard_normal(&mut rng));
            for t in 0..90 {
                let a = 0.2 + 0.15 * ((t / 15 + e) % 4) as f64;
                x += 0.2 * (a - x);
                read.push(x + noise * standard_normal(&mut rng));
                commands.push(a);
            }
            log.push(&read, &commands).unwrap();
        }
        log
    }

    fn least_squares(log: &JointLog, k: usize) -> Regressor {
        let s = samples(log, k, Direction::Forward).unwrap();
        let rows: Vec<usize> = (0..s.len()).collect();
        fit_linear(&s, &rows, Encoding::Raw).unwrap()
    }

    #[test]
    fn the_open_loop_fit_undoes_least_squares_bias_under_encoder_noise() {
        // Noise on the measured window biases one-step least squares (errors in variables:
        // here Δx = 0.022 − 0.296·x + 0.251·a for the true −0.2·x + 0.2·a), and run open loop
        // it drifts. The output-error fit is not biased by noise on the outputs (Ljung 1999,
        // Section 8.3).
        let log = first_order(0.05, 10);
        let f = least_squares(&log, 1);
        let (train, validation) = ([0, 1, 2, 3, 5, 6, 8, 9], [4, 7]);
        let (refined, score) = refine(&f, &log, (&train, &validation), 1).unwrap();
        assert!(score.kept, "{score:?}");
        assert!(
            score.open_loop_validation_rms < 0.85 * score.one_step_validation_rms,
            "{score:?}"
        );
        // Run open loop, the refined f is left with about the encoder's noise.
        assert!(score.open_loop_validation_rms < 0.06, "{score:?}");
        assert!(
            (open_loop_rms(&refined, &log, &validation, 1) - score.open_loop_validation_rms).abs()
                < 1e-15
        );
        // Its coefficients: Δx = 0.2·a − 0.2·x, from W = (intercept, x, a).
        let w = refined.coefficients().unwrap();
        println!(
            "{score:?}\nleast squares {:?}\nopen loop {w:?}",
            f.coefficients()
        );
        assert!(
            (w[1] + 0.2).abs() < 0.02 && (w[2] - 0.2).abs() < 0.02,
            "{w:?}"
        );
    }

    #[test]
    fn a_per_joint_model_is_refined_on_its_own_coefficients_only() {
        // Two joints, each `first_order`'s (joint 2 from another noise draw): a per-joint f
        // (W's rows: intercept, x₁, x₂, a₁, a₂) is refined with its cross terms kept at 0.
        let (one, two) = (first_order(0.05, 10), first_order(0.05, 12));
        let mut log = JointLog::new(2);
        for e in 0..10 {
            let (p1, c1) = one.episode(e);
            let (p2, c2) = two.episode(e + 2);
            let zip = |a: &[f64], b: &[f64]| -> Vec<f64> {
                a.iter().zip(b).flat_map(|(x, y)| [*x, *y]).collect()
            };
            log.push(&zip(p1, p2), &zip(c1, c2)).unwrap();
        }
        let s = samples(&log, 1, Direction::Forward).unwrap();
        let rows: Vec<usize> = (0..s.len()).collect();
        let f =
            crate::grounding::regressor::fit_per_joint_linear(&s, &rows, Encoding::Raw).unwrap();
        let (refined, score) = refine(&f, &log, (&[0, 1, 2, 3, 5, 6, 8, 9], &[4, 7]), 1).unwrap();
        assert!(score.kept, "{score:?}");
        let w = refined.coefficients().unwrap();
        assert_eq!([w[3], w[4], w[7], w[8]], [0.0; 4], "{w:?}");
        for (x, a) in [(w[2], w[6]), (w[5], w[9])] {
            assert!((x + 0.2).abs() < 0.02 && (a - 0.2).abs() < 0.02, "{w:?}");
        }
    }

    #[test]
    fn a_noise_free_linear_system_is_left_at_its_exact_fit() {
        let log = first_order(0.0, 4);
        let f = least_squares(&log, 1);
        assert!(open_loop_rms(&f, &log, &[0, 1, 2, 3], 1) < 1e-12);
        let (_, score) = refine(&f, &log, (&[0, 1, 2], &[3]), 1).unwrap();
        assert!(score.open_loop_validation_rms < 1e-12, "{score:?}");
    }

    #[test]
    fn names_and_limits() {
        assert_eq!(
            "open-loop".parse::<ForwardFit>().unwrap(),
            ForwardFit::OpenLoop
        );
        assert_eq!(ForwardFit::OneStep.to_string(), "one-step");
        assert!("two-step".parse::<ForwardFit>().is_err());
        let mut log = JointLog::new(40);
        log.push(&[0.0; 80], &[0.0; 40]).unwrap();
        let s = samples(&log, 1, Direction::Forward).unwrap();
        let f = fit_linear(&s, &[0], Encoding::Raw).unwrap();
        let err = refine(&f, &log, (&[0], &[0]), 1).unwrap_err().to_string();
        assert!(err.contains("at most 400 coefficients"), "{err}");
    }
}
