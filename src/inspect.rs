//! `ripe inspect`: what a user checks first — schema, episodes, steps, the episode-length
//! histogram, reward range, discrete state and action counts, probability ranges, metadata.

use std::collections::{BTreeMap, HashMap};

use serde::Serialize;

use crate::error::Result;
use crate::io::{Column, Episodes, LogSet, Needs, ScanOptions, ValuesRef, Visitor, scan};

/// How many distinct states or actions the report lists by count.
pub const TOP_VALUES: usize = 20;

/// The `ripe inspect` report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InspectReport {
    /// Files, in order, with their rows and row groups.
    pub files: Vec<FileSummary>,
    /// (canonical column, column in the file, Arrow type), in the format's order.
    pub schema: Vec<(String, String, String)>,
    /// Episodes.
    pub episodes: u64,
    /// Steps.
    pub steps: u64,
    /// Episodes whose last step is flagged terminal.
    pub terminal_episodes: u64,
    /// Episode length -> number of episodes.
    pub length_histogram: BTreeMap<usize, u64>,
    /// Smallest and largest reward.
    pub reward_range: Option<(f64, f64)>,
    /// Mean reward per step.
    pub reward_mean: Option<f64>,
    /// Range of behavior_prob.
    pub behavior_prob_range: Option<(f64, f64)>,
    /// Range of eval_prob.
    pub eval_prob_range: Option<(f64, f64)>,
    /// Distinct discrete states, and the most frequent ones with their counts.
    pub states: Option<ValueCounts>,
    /// Distinct discrete actions, and the most frequent ones with their counts.
    pub actions: Option<ValueCounts>,
    /// Every `ripe.*` metadata pair.
    pub metadata: BTreeMap<String, String>,
}

/// One file of the log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileSummary {
    /// Path.
    pub path: String,
    /// Rows.
    pub rows: u64,
    /// Row groups.
    pub row_groups: usize,
}

/// Counts of discrete values.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValueCounts {
    /// Distinct values.
    pub distinct: usize,
    /// Smallest and largest id.
    pub range: (i64, i64),
    /// The [`TOP_VALUES`] most frequent (value, count), most frequent first, ties by value.
    pub top: Vec<(i64, u64)>,
}

/// Summarises `log` in one streaming pass.
///
/// # Errors
/// Any data error of the scan.
pub fn inspect(log: &LogSet) -> Result<InspectReport> {
    let needs = Needs {
        state: log.all_have(Column::State),
        action: log.all_have(Column::Action),
        behavior_prob: log.all_have(Column::BehaviorProb),
        eval_prob: log.all_have(Column::EvalProb),
        terminal: true,
    };
    let options = ScanOptions {
        horizon: log.metadata.horizon,
        ..ScanOptions::new(needs)
    };
    let (state, stats) = scan(log, &options, &InspectPass)?;
    let arrow = &log.files[0].arrow_schema;
    let schema = Column::ALL
        .iter()
        .filter_map(|&c| {
            let r = log.schema().get(c)?;
            Some((
                c.name().to_string(),
                r.source.clone(),
                arrow.field(r.index).data_type().to_string(),
            ))
        })
        .collect();
    Ok(InspectReport {
        files: log
            .files
            .iter()
            .map(|f| FileSummary {
                path: f.path.display().to_string(),
                rows: f.rows,
                row_groups: f.row_groups.len(),
            })
            .collect(),
        schema,
        episodes: stats.episodes,
        steps: stats.steps,
        terminal_episodes: stats.terminal_episodes,
        length_histogram: state.lengths,
        reward_range: state.reward.range(),
        reward_mean: (state.reward.n > 0).then(|| state.reward.sum / state.reward.n as f64),
        behavior_prob_range: state.behavior.range(),
        eval_prob_range: state.eval.range(),
        states: counts(&state.states),
        actions: counts(&state.actions),
        metadata: log.metadata.all.iter().cloned().collect(),
    })
}

fn counts(map: &HashMap<i64, u64>) -> Option<ValueCounts> {
    if map.is_empty() {
        return None;
    }
    let mut all: Vec<(i64, u64)> = map.iter().map(|(k, v)| (*k, *v)).collect();
    all.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let lo = map.keys().min().copied().unwrap_or(0);
    let hi = map.keys().max().copied().unwrap_or(0);
    Some(ValueCounts {
        distinct: all.len(),
        range: (lo, hi),
        top: all.into_iter().take(TOP_VALUES).collect(),
    })
}

#[derive(Debug, Clone, Copy, Default)]
struct Range {
    lo: f64,
    hi: f64,
    sum: f64,
    n: u64,
}

impl Range {
    fn add(&mut self, x: &[f64]) {
        for &v in x {
            if self.n == 0 {
                (self.lo, self.hi) = (v, v);
            }
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
            self.sum += v;
            self.n += 1;
        }
    }

    fn merge(&mut self, o: &Range) {
        if o.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *o;
            return;
        }
        self.lo = self.lo.min(o.lo);
        self.hi = self.hi.max(o.hi);
        self.sum += o.sum;
        self.n += o.n;
    }

    fn range(&self) -> Option<(f64, f64)> {
        (self.n > 0).then_some((self.lo, self.hi))
    }
}

#[derive(Debug, Default)]
struct InspectState {
    lengths: BTreeMap<usize, u64>,
    reward: Range,
    behavior: Range,
    eval: Range,
    states: HashMap<i64, u64>,
    actions: HashMap<i64, u64>,
}

struct InspectPass;

impl Visitor for InspectPass {
    type State = InspectState;

    fn init(&self) -> InspectState {
        InspectState::default()
    }

    fn visit(&self, s: &mut InspectState, episodes: &Episodes<'_>) -> Result<()> {
        for r in episodes.ranges() {
            *s.lengths.entry(r.len()).or_default() += 1;
        }
        let steps = &episodes.steps;
        s.reward.add(steps.reward);
        if let Some(p) = steps.behavior_prob {
            s.behavior.add(p);
        }
        if let Some(p) = steps.eval_prob {
            s.eval.add(p);
        }
        if let Some(ValuesRef::Discrete(x)) = steps.state {
            x.iter().for_each(|v| *s.states.entry(*v).or_default() += 1);
        }
        if let Some(ValuesRef::Discrete(x)) = steps.action {
            x.iter()
                .for_each(|v| *s.actions.entry(*v).or_default() += 1);
        }
        Ok(())
    }

    fn merge(&self, into: &mut InspectState, other: InspectState) {
        for (k, v) in other.lengths {
            *into.lengths.entry(k).or_default() += v;
        }
        into.reward.merge(&other.reward);
        into.behavior.merge(&other.behavior);
        into.eval.merge(&other.eval);
        for (k, v) in other.states {
            *into.states.entry(k).or_default() += v;
        }
        for (k, v) in other.actions {
            *into.actions.entry(k).or_default() += v;
        }
    }
}
