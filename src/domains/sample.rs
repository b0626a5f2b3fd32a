//! Sampling logs from any [`Environment`] with any [`Policy`]: one RNG stream per episode,
//! derived from the seed and the episode index, so the bytes written do not depend on the
//! thread count.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::env::{EnvInfo, Environment, Point, Space, Transition};
use crate::error::Result;
use crate::io::{Steps, Values};
use crate::policies::Policy;

/// Episodes generated per parallel chunk: its columns, a few megabytes, are freed and allocated
/// again chunk after chunk, which the allocator serves from memory it keeps (see `src/main.rs`).
const CHUNK_EPISODES: usize = 1024;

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
    buffers: (&mut Point, &mut Point),
    visit: impl FnMut(&Point, &Point, f64, Transition),
) {
    run_episode_with(
        env,
        horizon,
        rng,
        buffers,
        |obs, rng, action| policy.sample_with_prob(obs, rng, action),
        visit,
    );
}

/// [`run_episode`] with the policy's step as a closure: `act(S_t, rng, A_t)` draws A_t into its
/// buffer and returns what `visit` receives with it (π(A_t|S_t), or more).
fn run_episode_with<E: Environment, P>(
    env: &E,
    horizon: usize,
    rng: &mut ChaCha8Rng,
    (obs, action): (&mut Point, &mut Point),
    mut act: impl FnMut(&Point, &mut ChaCha8Rng, &mut Point) -> P,
    mut visit: impl FnMut(&Point, &Point, P, Transition),
) {
    let mut state = env.reset(rng);
    for _ in 0..horizon {
        env.observe(&state, obs);
        let probs = act(obs, rng, action);
        let tr = env.step(&mut state, action, rng);
        visit(obs, action, probs, tr);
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

/// A column of observations or actions being filled, with room for `rows` steps.
pub(crate) fn column_for(space: &Space, rows: usize) -> Values {
    match space {
        Space::Discrete { .. } => Values::Discrete(Vec::with_capacity(rows)),
        Space::Box { low, .. } => Values::Vector {
            dim: low.len(),
            data: Vec::with_capacity(rows.saturating_mul(low.len())),
        },
    }
}

/// Appends `point` to `column`.
pub(crate) fn push(column: &mut Values, point: &Point) {
    match (column, point) {
        (Values::Discrete(v), Point::Discrete(i)) => v.push(*i as i64),
        (Values::Vector { data, .. }, Point::Vector(x)) => data.extend_from_slice(x),
        (Values::Vector { data, .. }, Point::Discrete(i)) => data.push(*i as f64),
        (Values::Discrete(v), Point::Vector(x)) => v.push(x.first().map_or(0, |&f| f as i64)),
    }
}

/// π(a|s) of every (s, a) of a discrete observation space and a discrete action space, looked
/// up per step instead of asked: a policy's probability is a function of s and a, so the table
/// holds the numbers [`Policy::prob`] gives. Empty for other spaces (and more than
/// [`MAX_TABLE`] pairs), where every lookup asks the policy.
struct ProbTable {
    actions: usize,
    probs: Vec<f64>,
}

impl ProbTable {
    /// The table of `policy` in the spaces of `info`.
    fn new(policy: &dyn Policy, info: &EnvInfo) -> Self {
        let (Space::Discrete { n: states }, Space::Discrete { n: actions }) =
            (&info.observation, &info.action)
        else {
            return ProbTable {
                actions: 0,
                probs: Vec::new(),
            };
        };
        let len = states
            .checked_mul(*actions)
            .filter(|&n| n <= MAX_TABLE)
            .unwrap_or(0);
        let probs = (0..len)
            .map(|i| policy.prob(&Point::Discrete(i / actions), &Point::Discrete(i % actions)))
            .collect();
        ProbTable {
            actions: *actions,
            probs,
        }
    }

    fn is_empty(&self) -> bool {
        self.probs.is_empty()
    }

    /// π(`action`|`obs`) of `policy`, from the table where it holds the pair.
    #[inline]
    fn prob(&self, policy: &dyn Policy, obs: &Point, action: &Point) -> f64 {
        let entry = match (obs, action) {
            (Point::Discrete(s), Point::Discrete(a)) if *a < self.actions => s
                .checked_mul(self.actions)
                .and_then(|i| self.probs.get(i + a)),
            _ => None,
        };
        entry.copied().unwrap_or_else(|| policy.prob(obs, action))
    }
}

/// The most entries a [`ProbTable`] holds.
const MAX_TABLE: usize = 1 << 16;

/// The most rows a chunk reserves per column up front (its episodes × L, capped so that a long
/// horizon does not reserve far more than it fills).
const MAX_RESERVED_ROWS: usize = 1 << 22;

fn sample_chunk<E: Environment>(
    env: &E,
    behavior: &dyn Policy,
    eval: Option<&dyn Policy>,
    options: &SampleOptions,
    episodes: std::ops::Range<u64>,
) -> Steps {
    let info = env.info();
    let rows = usize::try_from(episodes.end - episodes.start)
        .unwrap_or(usize::MAX)
        .saturating_mul(options.horizon)
        .min(MAX_RESERVED_ROWS);
    let mut out = Steps {
        episode: Vec::with_capacity(rows),
        step: Vec::with_capacity(rows),
        reward: Vec::with_capacity(rows),
        ..Steps::default()
    };
    let mut states = column_for(&info.observation, rows);
    let mut actions = column_for(&info.action, rows);
    let mut behavior_prob = Vec::with_capacity(rows);
    let mut eval_prob = Vec::with_capacity(if eval.is_some() { rows } else { 0 });
    let mut terminal = Vec::with_capacity(rows);
    let mut obs = info.observation.point();
    let mut action = info.action.point();
    let behavior_table = ProbTable::new(behavior, &info);
    let eval_table = eval.map(|p| (p, ProbTable::new(p, &info)));
    // (π_b(A|s), π_e(A|s)) of the action drawn; π_e's is NaN (and unused) without `eval`.
    let mut paired = eval.map(|e| behavior.paired_sampler(e));
    let mut act = |obs: &Point, rng: &mut ChaCha8Rng, action: &mut Point| {
        if behavior_table.is_empty() {
            return match &mut paired {
                Some(sampler) => sampler(obs, rng, action),
                None => (behavior.sample_with_prob(obs, rng, action), f64::NAN),
            };
        }
        behavior.sample(obs, rng, action);
        let e = eval_table
            .as_ref()
            .map_or(f64::NAN, |(p, table)| table.prob(*p, obs, action));
        (behavior_table.prob(behavior, obs, action), e)
    };
    for e in episodes {
        let mut rng = episode_rng(options.seed, e);
        let mut t = 0;
        run_episode_with(
            env,
            options.horizon,
            &mut rng,
            (&mut obs, &mut action),
            &mut act,
            |obs, action, (b, p), tr| {
                behavior_prob.push(b);
                if eval.is_some() {
                    eval_prob.push(p);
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
