//! The cross-entropy method (Rubinstein, 1999) over a parameter vector: sample a population
//! from N(μ, diag σ²), keep the elite fraction with the highest objective, refit μ and σ to
//! the elite, repeat.

use rayon::prelude::*;

use crate::domains::noise::standard_normal;
use crate::domains::sample::episode_rng;

/// Settings of a CEM run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CemOptions {
    /// Iterations.
    pub iterations: usize,
    /// Candidates per iteration.
    pub population: usize,
    /// Share of the population kept as the elite.
    pub elite_fraction: f64,
    /// Initial σ of every parameter.
    pub initial_std: f64,
    /// Added to σ after every refit, so the search does not collapse early.
    pub extra_std: f64,
    /// Seed of the candidates' draws.
    pub seed: u64,
}

/// Maximises `objective(θ, iteration)` from `mean`, returning the final mean. Candidates are
/// drawn from one stream per (iteration, candidate) and evaluated in parallel, so the result
/// does not depend on the thread count.
pub fn cem(
    mean: &[f64],
    options: &CemOptions,
    objective: impl Fn(&[f64], usize) -> f64 + Sync,
) -> Vec<f64> {
    let dim = mean.len();
    let mut mu = mean.to_vec();
    let mut sigma = vec![options.initial_std; dim];
    let elite = ((options.population as f64 * options.elite_fraction).round() as usize)
        .clamp(1, options.population.max(1));
    for it in 0..options.iterations {
        let mut scored: Vec<(f64, Vec<f64>)> = (0..options.population)
            .into_par_iter()
            .map(|k| {
                let mut rng = episode_rng(options.seed, (it * options.population + k) as u64);
                let theta: Vec<f64> = mu
                    .iter()
                    .zip(&sigma)
                    .map(|(m, s)| m + s * standard_normal(&mut rng))
                    .collect();
                (objective(&theta, it), theta)
            })
            .collect();
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        let top = &scored[..elite];
        for d in 0..dim {
            let m = top.iter().map(|(_, t)| t[d]).sum::<f64>() / elite as f64;
            let v = top.iter().map(|(_, t)| (t[d] - m).powi(2)).sum::<f64>() / elite as f64;
            mu[d] = m;
            sigma[d] = v.sqrt() + options.extra_std;
        }
    }
    mu
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_maximum_of_a_quadratic() {
        // f(θ) = −‖θ − (1, −2, 3)‖²: the optimum is (1, −2, 3).
        let target = [1.0, -2.0, 3.0];
        let options = CemOptions {
            iterations: 40,
            population: 64,
            elite_fraction: 0.2,
            initial_std: 2.0,
            extra_std: 0.0,
            seed: 3,
        };
        let f = |t: &[f64], _: usize| {
            -t.iter()
                .zip(&target)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
        };
        let mu = cem(&[0.0; 3], &options, f);
        for (m, t) in mu.iter().zip(&target) {
            assert!((m - t).abs() < 1e-3, "{mu:?}");
        }
        // Same seed, same answer on one thread.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(pool.install(|| cem(&[0.0; 3], &options, f)), mu);
    }
}
