//! Fitting one candidate's parameters by replaying the measured episodes through the simulator
//! with the effect in place: least squares on the open-loop residuals of the variables the
//! effect can change (an output-error fit, unbiased under white measurement noise, unlike a
//! fit on one-step residuals whose inputs carry that noise).
//!
//! # Method
//! A grid over the parameters' ranges (every integer of an integer parameter; 13 points of a
//! single continuous one, 7 per parameter of several), then Nelder–Mead from the best grid
//! point over the continuous parameters, in coordinates u ∈ \[0, 1\] along each range (log
//! ranges searched in log space), clamped to the range. Standard errors from the
//! Gauss–Newton approximation at the optimum: Cov ≈ s²·(JᵀJ)⁻¹, s² = RSS/(n − k), J the
//! residuals' Jacobian by central differences (one-sided at a bound). The residuals of an
//! open-loop replay are correlated in time, so these are optimistic; an integer parameter
//! reports its resolution, half a unit, instead.
//!
//! Hand-written rather than taken from `argmin`: the problems have a few bounded parameters
//! (one to three per effect, about a dozen when [`fit_with`] refits a joint's named effects
//! together) and an objective that is a replay, and a 60-line simplex with clamping is less
//! than `argmin`'s solver and executor plumbing for it.

use faer::{Mat, Side};
use rayon::prelude::*;
use serde::Serialize;

use super::effect::{Candidate, Scale};
use super::replay::{Mode, Replay, residuals_of, sum_of_squares};

/// A candidate's fitted parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// The values that minimise the residual sum of squares, in parameter order.
    pub params: Vec<f64>,
    /// Their standard errors (half a unit for an integer parameter; `None` where the
    /// residuals do not depend on it).
    pub std_errors: Vec<Option<f64>>,
    /// The residual sum of squares at `params`.
    pub rss: f64,
    /// The number of residuals.
    pub n: usize,
    /// Replays of all episodes the fit used.
    pub evaluations: usize,
}

/// Grid points per parameter for a candidate of `k` parameters.
fn grid_size(k: usize) -> usize {
    if k <= 1 { 13 } else { 7 }
}

/// The residual sum of squares of `candidate` at `params` over `episodes`.
pub fn objective<R: Replay>(
    sim: &R,
    model: &R::Model,
    candidate: &Candidate,
    params: &[f64],
    episodes: &[R::Episode],
) -> (f64, usize) {
    let m = sim.apply(model, candidate, params);
    let r = residuals_of(sim, &m, episodes, Mode::OpenLoop, &candidate.variables);
    let (rss, n) = sum_of_squares(&r, &candidate.variables);
    (if rss.is_finite() { rss } else { f64::INFINITY }, n)
}

/// Fits `candidate`'s parameters to `episodes` under `model`.
pub fn fit<R: Replay>(
    sim: &R,
    model: &R::Model,
    candidate: &Candidate,
    episodes: &[R::Episode],
) -> Fit {
    fit_with(sim, model, candidate, &[], episodes).0
}

/// Fits `candidate` jointly with `others`, effects already in `model` at its site whose
/// continuous parameters are refitted with it (stepwise selection with re-estimation: an
/// effect named early may have stood in for the one now tried). Returns the candidate's fit
/// and each other's refitted part; all share the joint residual sum of squares.
///
/// # Method
/// The grid runs over the candidate's parameters with the others at their values in `model`,
/// their integer parameters also one step either side (a delay named against a stiff servo
/// stands in for a shorter delay and a backlash: naming the backlash must be able to give
/// the cycle back); then Nelder–Mead over every continuous parameter, from the best grid point of each
/// assignment of the integer parameters when there are others (a delay fitted against a
/// stiff servo is not the delay fitted with it), from the best grid point alone otherwise.
pub fn fit_with<R: Replay>(
    sim: &R,
    model: &R::Model,
    candidate: &Candidate,
    others: &[Candidate],
    episodes: &[R::Episode],
) -> (Fit, Vec<Fit>) {
    let parts: Vec<&Candidate> = others.iter().chain([candidate]).collect();
    let joint = Candidate::joint(&parts);
    let own = joint.params.len() - candidate.params.len();
    let grids: Vec<Vec<f64>> = joint
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if i < own {
                p.neighbours()
            } else {
                p.grid(p.points.unwrap_or(grid_size(candidate.params.len())))
            }
        })
        .collect();
    let points = cartesian(&grids);
    let scored: Vec<(f64, usize)> = points
        .par_iter()
        .map(|x| objective(sim, model, &joint, x, episodes))
        .collect();
    let n = scored.first().map_or(0, |s| s.1);
    let mut evaluations = points.len();
    let k = joint.params.len();
    let integer: Vec<usize> = (0..k)
        .filter(|&i| joint.params[i].scale == Scale::Integer)
        .collect();
    let free: Vec<usize> = (0..k).filter(|i| !integer.contains(i)).collect();
    // The best grid point of each integer assignment, best first.
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| scored[a].0.total_cmp(&scored[b].0).then(a.cmp(&b)));
    let mut starts: Vec<usize> = Vec::new();
    let assignment = |j: usize| -> Vec<f64> { integer.iter().map(|&p| points[j][p]).collect() };
    for &i in &order {
        if !starts.iter().any(|&j| assignment(j) == assignment(i)) {
            starts.push(i);
        }
    }
    starts.truncate(if others.is_empty() { 1 } else { starts.len() });
    let (mut params, mut rss) = (points[order[0]].clone(), scored[order[0]].0);
    let step = candidate
        .params
        .iter()
        .map(|p| 1.0 / (p.points.unwrap_or(grid_size(candidate.params.len())).max(2) - 1) as f64)
        .fold(1.0, f64::min);
    if !free.is_empty() {
        let refined: Vec<(Vec<f64>, f64, usize)> = starts
            .par_iter()
            .filter(|&&i| scored[i].0 > 0.0)
            .map(|&i| {
                let base = &points[i];
                let to_params = |u: &[f64]| {
                    let mut x = base.clone();
                    for (&j, &uj) in free.iter().zip(u) {
                        x[j] = joint.params[j].at(uj);
                    }
                    x
                };
                let start: Vec<f64> = free
                    .iter()
                    .map(|&j| joint.params[j].position(base[j]))
                    .collect();
                let (u, f, used) = nelder_mead(
                    |u| objective(sim, model, &joint, &to_params(u), episodes).0,
                    &start,
                    step,
                    scored[i].0,
                );
                (to_params(&u), f, used)
            })
            .collect();
        for (x, f, used) in refined {
            evaluations += used;
            if f < rss {
                (params, rss) = (x, f);
            }
        }
    }
    let (std_errors, used) = std_errors(sim, model, &joint, &params, rss, n, episodes);
    let part = |from: usize, to: usize| Fit {
        params: params[from..to].to_vec(),
        std_errors: std_errors[from..to].to_vec(),
        rss,
        n,
        evaluations: evaluations + used,
    };
    let mut from = 0;
    let refitted = others
        .iter()
        .map(|o| {
            from += o.params.len();
            part(from - o.params.len(), from)
        })
        .collect();
    (part(own, k), refitted)
}

/// Every combination of one value from each grid.
fn cartesian(grids: &[Vec<f64>]) -> Vec<Vec<f64>> {
    grids.iter().fold(vec![Vec::new()], |acc, g| {
        acc.iter()
            .flat_map(|x| {
                g.iter().map(move |&v| {
                    let mut y = x.clone();
                    y.push(v);
                    y
                })
            })
            .collect()
    })
}

/// Nelder–Mead (reflection 1, expansion 2, contraction ½, shrink ½) on \[0, 1\]^d from `start`
/// with edge `step`, whose value is `f_start`. Returns the best point, its value and the number
/// of evaluations.
fn nelder_mead(
    f: impl Fn(&[f64]) -> f64,
    start: &[f64],
    step: f64,
    f_start: f64,
) -> (Vec<f64>, f64, usize) {
    let d = start.len();
    let clamp = |x: Vec<f64>| x.into_iter().map(|v| v.clamp(0.0, 1.0)).collect::<Vec<_>>();
    let mut simplex: Vec<(Vec<f64>, f64)> = vec![(start.to_vec(), f_start)];
    let mut used = 0;
    for i in 0..d {
        let mut x = start.to_vec();
        x[i] = if x[i] + step <= 1.0 {
            x[i] + step
        } else {
            x[i] - step
        };
        let fx = f(&x);
        used += 1;
        simplex.push((x, fx));
    }
    let max_iterations = 60 * d;
    for _ in 0..max_iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[d].1);
        let size = simplex[1..]
            .iter()
            .flat_map(|(x, _)| x.iter().zip(&simplex[0].0).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        if size < 1e-7 || (worst - best).abs() <= 1e-12 * best.abs() {
            break;
        }
        let centroid: Vec<f64> = (0..d)
            .map(|j| simplex[..d].iter().map(|(x, _)| x[j]).sum::<f64>() / d as f64)
            .collect();
        let towards = |t: f64| {
            clamp(
                centroid
                    .iter()
                    .zip(&simplex[d].0)
                    .map(|(c, w)| c + t * (c - w))
                    .collect(),
            )
        };
        let reflected = towards(1.0);
        let fr = f(&reflected);
        used += 1;
        if fr < simplex[0].1 {
            let expanded = towards(2.0);
            let fe = f(&expanded);
            used += 1;
            simplex[d] = if fe < fr {
                (expanded, fe)
            } else {
                (reflected, fr)
            };
        } else if fr < simplex[d - 1].1 {
            simplex[d] = (reflected, fr);
        } else {
            let contracted = towards(-0.5);
            let fc = f(&contracted);
            used += 1;
            if fc < simplex[d].1 {
                simplex[d] = (contracted, fc);
            } else {
                let b = simplex[0].0.clone();
                for (x, fx) in simplex.iter_mut().skip(1) {
                    *x = x
                        .iter()
                        .zip(&b)
                        .map(|(v, bv)| bv + 0.5 * (v - bv))
                        .collect();
                    *fx = f(x);
                    used += 1;
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, fx) = simplex.swap_remove(0);
    (x, fx, used)
}

/// Residuals of `candidate`'s variables at `params`, concatenated.
fn residual_vector<R: Replay>(
    sim: &R,
    model: &R::Model,
    candidate: &Candidate,
    params: &[f64],
    episodes: &[R::Episode],
) -> Vec<f64> {
    let m = sim.apply(model, candidate, params);
    residuals_of(sim, &m, episodes, Mode::OpenLoop, &candidate.variables)
        .iter()
        .flat_map(|r| {
            (0..r.steps()).flat_map(move |t| candidate.variables.iter().map(move |&v| r.at(t, v)))
        })
        .collect()
}

/// Gauss–Newton standard errors of the continuous parameters at `params`, and the replays
/// they took.
fn std_errors<R: Replay>(
    sim: &R,
    model: &R::Model,
    candidate: &Candidate,
    params: &[f64],
    rss: f64,
    n: usize,
    episodes: &[R::Episode],
) -> (Vec<Option<f64>>, usize) {
    let k = params.len();
    let free: Vec<usize> = (0..k)
        .filter(|&i| candidate.params[i].scale != Scale::Integer)
        .collect();
    let mut out: Vec<Option<f64>> = candidate
        .params
        .iter()
        .map(|p| (p.scale == Scale::Integer).then_some(0.5))
        .collect();
    if free.is_empty() || n <= k {
        return (out, 0);
    }
    let columns: Vec<Vec<f64>> = free
        .iter()
        .map(|&i| {
            let p = &candidate.params[i];
            let h = 1e-4 * (p.hi - p.lo).abs().max(params[i].abs() * 1e-2);
            let (a, b) = ((params[i] - h).max(p.lo), (params[i] + h).min(p.hi));
            let at = |v: f64| {
                let mut x = params.to_vec();
                x[i] = v;
                residual_vector(sim, model, candidate, &x, episodes)
            };
            let (ra, rb) = (at(a), at(b));
            // r = y − ŷ, so ∂ŷ/∂θ = −∂r/∂θ; the sign does not matter in JᵀJ.
            ra.iter().zip(&rb).map(|(x, y)| (y - x) / (b - a)).collect()
        })
        .collect();
    let d = free.len();
    let jtj = Mat::from_fn(d, d, |a, b| {
        columns[a]
            .iter()
            .zip(&columns[b])
            .map(|(x, y)| x * y)
            .sum::<f64>()
    });
    let s2 = rss / (n - k) as f64;
    if let Ok(eig) = jtj.self_adjoint_eigen(Side::Lower) {
        let (u, s) = (eig.U(), eig.S());
        let top = (0..d).map(|j| s[j]).fold(0.0, f64::max);
        for (a, &i) in free.iter().enumerate() {
            let inv: f64 = (0..d)
                .filter(|&j| s[j] > top * 1e-12 && s[j] > 0.0)
                .map(|j| u[(a, j)].powi(2) / s[j])
                .sum();
            let identified = (0..d).any(|j| s[j] > top * 1e-12 && s[j] > 0.0);
            out[i] = identified.then(|| (s2 * inv).sqrt());
        }
    }
    (out, 2 * d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nelder_mead_finds_a_bounded_quadratic_minimum() {
        let f = |u: &[f64]| (u[0] - 0.3).powi(2) + 2.0 * (u[1] - 0.8).powi(2);
        let (u, fu, _) = nelder_mead(f, &[0.5, 0.5], 0.2, f(&[0.5, 0.5]));
        assert!(
            (u[0] - 0.3).abs() < 1e-3 && (u[1] - 0.8).abs() < 1e-3,
            "{u:?}"
        );
        assert!(fu < 1e-6);
        // A minimum outside the box ends on its edge.
        let g = |u: &[f64]| (u[0] - 1.5).powi(2);
        let (v, _, _) = nelder_mead(g, &[0.5], 0.1, g(&[0.5]));
        assert!((v[0] - 1.0).abs() < 1e-6, "{v:?}");
    }

    #[test]
    fn the_cartesian_grid_lists_every_combination() {
        let c = cartesian(&[vec![1.0, 2.0], vec![3.0, 4.0, 5.0]]);
        assert_eq!(c.len(), 6);
        assert_eq!(c[4], vec![2.0, 4.0]);
    }
}
