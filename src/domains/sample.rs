//! Sampling logs from any [`Environment`] with any [`Policy`]: one RNG stream per episode,
//! derived from the seed and the episode index, so the bytes written do not depend on the
//! thread count.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::env::{Environment, Point, Space, Transition};
use crate::error::Result;
use crate::io::{Steps, Values};
use crate::policies::Policy;

/// Episodes generated per parallel chunk.
const CHUNK_EPISODES: usize = 8192;

/// How many episodes, of what length, from which seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleOptions {
    /// Episodes m.
    pub episodes: u64,
    /// L: an episode stops after this many steps if it has not terminated.
    pub horizon: usize,
    /// The seed every episode's stream derives from.
    pub seed: u64,
}

/// The RNG stream of episode `episode` under `seed`.
pub fn episode_rng(seed: u64, episode: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(episode);
    rng
}

/// Draws an index from the distribution `probs` with a uniform `u` in [0, 1).
pub fn draw(probs: &[f64], u: f64) -> usize {
    let mut acc = 0.0;
    for (i, &p) in probs.iter().enumerate() {
        acc += p;
        if u < acc {
            return i;
        }
    }
    probs.iter().rposition(|&p| p > 0.0).unwrap_or(0)
}

/// Runs one episode of `policy` in `env`, at most `horizon` steps, drawing from `rng`, and calls
/// `visit(S_t, A_t, π(A_t|S_t), transition)` after every step. `obs` and `action` are reusable buffers.
/// Every episode ripe simulates goes through here, so logs, rollouts and Monte Carlo truths of
/// the same seed draw the same numbers in the same order: reset, then per step the policy's
/// draws and the environment's.
pub fn run_episode<E: Environment>(
    env: &E,
    policy: &dyn Policy,
    horizon: usize,
    rng: &mut ChaCha8Rng,
    (obs, action): (&mut Point, &mut Point),
    mut visit: impl FnMut(&Point, &Point, f64, Transition),
) {
    let mut state = env.reset(rng);
    for _ in 0..horizon {
        env.observe(&state, obs);
        let prob = policy.sample_with_prob(obs, rng, action);
        let tr = env.step(&mut state, action, rng);
        visit(obs, action, prob, tr);
        if tr.terminal {
            break;
        }
    }
}

/// Runs `behavior` in `env` for `options.episodes` episodes and hands the steps to `sink` in
/// episode order, in chunks. `eval` adds an `eval_prob` column.
///
/// # Errors
/// Whatever `sink` returns.
pub fn sample<E: Environment>(
    env: &E,
    behavior: &dyn Policy,
    eval: Option<&dyn Policy>,
    options: &SampleOptions,
    mut sink: impl FnMut(Steps) -> Result<()>,
) -> Result<()> {
    let chunks = options.episodes.div_ceil(CHUNK_EPISODES as u64);
    let wave = (2 * rayon::current_num_threads()).max(2) as u64;
    let mut start = 0;
    while start < chunks {
        let end = (start + wave).min(chunks);
        let parts: Vec<Steps> = (start..end)
            .into_par_iter()
            .map(|c| {
                let first = c * CHUNK_EPISODES as u64;
                let last = (first + CHUNK_EPISODES as u64).min(options.episodes);
                sample_chunk(env, behavior, eval, options, first..last)
            })
            .collect();
        for part in parts {
            sink(part)?;
        }
        start = end;
    }
    Ok(())
}

/// A column of observations or actions being filled.
fn column_for(space: &Space) -> Values {
    match space {
        Space::Discrete { .. } => Values::Discrete(Vec::new()),
        Space::Box { low, .. } => Values::Vector {
            dim: low.len(),
            data: Vec::new(),
        },
    }
}

fn push(column: &mut Values, point: &Point) {
    match (column, point) {
        (Values::Discrete(v), Point::Discrete(i)) => v.push(*i as i64),
        (Values::Vector { data, .. }, Point::Vector(x)) => data.extend_from_slice(x),
        (Values::Vector { data, .. }, Point::Discrete(i)) => data.push(*i as f64),
        (Values::Discrete(v), Point::Vector(x)) => v.push(x.first().map_or(0, |&f| f as i64)),
    }
}

fn sample_chunk<E: Environment>(
    env: &E,
    behavior: &dyn Policy,
    eval: Option<&dyn Policy>,
    options: &SampleOptions,
    episodes: std::ops::Range<u64>,
) -> Steps {
    let info = env.info();
    let mut out = Steps::default();
    let mut states = column_for(&info.observation);
    let mut actions = column_for(&info.action);
    let mut behavior_prob = Vec::new();
    let mut eval_prob = Vec::new();
    let mut terminal = Vec::new();
    let mut obs = info.observation.point();
    let mut action = info.action.point();
    for e in episodes {
        let mut rng = episode_rng(options.seed, e);
        let mut t = 0;
        run_episode(
            env,
            behavior,
            options.horizon,
            &mut rng,
            (&mut obs, &mut action),
            |obs, action, prob, tr| {
                behavior_prob.push(prob);
                if let Some(p) = eval {
                    eval_prob.push(p.prob(obs, action));
                }
                out.episode.push(e as i64);
                out.step.push(t);
                out.reward.push(tr.reward);
                push(&mut states, obs);
                push(&mut actions, action);
                terminal.push(tr.terminal);
                t += 1;
            },
        );
    }
    out.state = Some(states);
    out.action = Some(actions);
    out.behavior_prob = Some(behavior_prob);
    out.eval_prob = eval.map(|_| eval_prob);
    out.terminal = Some(terminal);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domains::gridworld::Gridworld;
    use crate::policy::TabularPolicy;

    #[test]
    fn same_seed_same_steps_whatever_the_threads() {
        let world = Gridworld::new(0.1).unwrap();
        let pi = TabularPolicy::from_rows(&vec![vec![0.25; 4]; 16]).unwrap();
        let options = SampleOptions {
            episodes: 20_000,
            horizon: 100,
            seed: 7,
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut all = Vec::new();
                sample(&world, &pi, None, &options, |s| {
                    all.push(s);
                    Ok(())
                })
                .unwrap();
                all
            })
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two);
        let total: usize = one.iter().map(Steps::len).sum();
        assert!(total > 20_000);
        // A different seed gives different data.
        let other = SampleOptions { seed: 8, ..options };
        let mut first = None;
        sample(&world, &pi, None, &other, |s| {
            first.get_or_insert(s);
            Ok(())
        })
        .unwrap();
        assert_ne!(first.as_ref(), one.first());
    }

    #[test]
    fn draw_follows_the_distribution() {
        assert_eq!(draw(&[0.25, 0.75], 0.2), 0);
        assert_eq!(draw(&[0.25, 0.75], 0.3), 1);
        assert_eq!(draw(&[0.5, 0.5, 0.0], 0.999_999_999_999), 1);
    }
}
