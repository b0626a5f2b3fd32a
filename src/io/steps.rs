//! Decoded steps as plain columns, and [`Episodes`]: a run of complete episodes, the unit
//! every kernel and estimator consumes.
//!
//! Arrow and Parquet end at this boundary: estimators see `&[f64]` and `&[i64]` only.

use std::ops::Range;

/// An owned state or action column.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// Integer ids, one per step.
    Discrete(Vec<i64>),
    /// Row-major vectors of `dim` float64 each.
    Vector {
        /// Length of each vector.
        dim: usize,
        /// `dim` values per step.
        data: Vec<f64>,
    },
}

/// A borrowed state or action column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ValuesRef<'a> {
    /// Integer ids, one per step.
    Discrete(&'a [i64]),
    /// Row-major vectors of `dim` float64 each.
    Vector {
        /// Length of each vector.
        dim: usize,
        /// `dim` values per step.
        data: &'a [f64],
    },
}

impl Values {
    fn empty_like(&self) -> Values {
        match self {
            Values::Discrete(_) => Values::Discrete(Vec::new()),
            Values::Vector { dim, .. } => Values::Vector {
                dim: *dim,
                data: Vec::new(),
            },
        }
    }

    fn view(&self, rows: Range<usize>) -> ValuesRef<'_> {
        match self {
            Values::Discrete(v) => ValuesRef::Discrete(&v[rows]),
            Values::Vector { dim, data } => ValuesRef::Vector {
                dim: *dim,
                data: &data[rows.start * dim..rows.end * dim],
            },
        }
    }

    fn extend(&mut self, other: ValuesRef<'_>) -> bool {
        match (self, other) {
            (Values::Discrete(a), ValuesRef::Discrete(b)) => a.extend_from_slice(b),
            (Values::Vector { dim, data }, ValuesRef::Vector { dim: d, data: b }) if *dim == d => {
                data.extend_from_slice(b)
            }
            _ => return false,
        }
        true
    }
}

impl<'a> ValuesRef<'a> {
    /// The discrete ids, when the column holds ids.
    pub fn as_discrete(&self) -> Option<&'a [i64]> {
        match self {
            ValuesRef::Discrete(v) => Some(v),
            ValuesRef::Vector { .. } => None,
        }
    }

    fn to_owned(self) -> Values {
        match self {
            ValuesRef::Discrete(v) => Values::Discrete(v.to_vec()),
            ValuesRef::Vector { dim, data } => Values::Vector {
                dim,
                data: data.to_vec(),
            },
        }
    }
}

/// Decoded rows of one file, in file order, as plain columns. Optional columns are `None`
/// when the file lacks them or the computation did not ask for them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Steps {
    /// Index of the file in the log set.
    pub file: usize,
    /// Row index, within the file, of the first row.
    pub first_row: u64,
    /// Episode id per step.
    pub episode: Vec<i64>,
    /// t per step.
    pub step: Vec<i64>,
    /// R_t per step.
    pub reward: Vec<f64>,
    /// S_t per step.
    pub state: Option<Values>,
    /// A_t per step.
    pub action: Option<Values>,
    /// π_b(A_t|S_t) per step.
    pub behavior_prob: Option<Vec<f64>>,
    /// π_e(A_t|S_t) per step.
    pub eval_prob: Option<Vec<f64>>,
    /// Terminal flag per step.
    pub terminal: Option<Vec<bool>>,
}

/// A borrowed range of [`Steps`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepsView<'a> {
    /// Index of the file in the log set.
    pub file: usize,
    /// Row index, within the file, of the first row.
    pub first_row: u64,
    /// Episode id per step.
    pub episode: &'a [i64],
    /// t per step.
    pub step: &'a [i64],
    /// R_t per step.
    pub reward: &'a [f64],
    /// S_t per step.
    pub state: Option<ValuesRef<'a>>,
    /// A_t per step.
    pub action: Option<ValuesRef<'a>>,
    /// π_b(A_t|S_t) per step.
    pub behavior_prob: Option<&'a [f64]>,
    /// π_e(A_t|S_t) per step.
    pub eval_prob: Option<&'a [f64]>,
    /// Terminal flag per step.
    pub terminal: Option<&'a [bool]>,
}

impl Steps {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.episode.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.episode.is_empty()
    }

    /// A view of `rows`.
    pub fn view(&self, rows: Range<usize>) -> StepsView<'_> {
        StepsView {
            file: self.file,
            first_row: self.first_row + rows.start as u64,
            episode: &self.episode[rows.clone()],
            step: &self.step[rows.clone()],
            reward: &self.reward[rows.clone()],
            state: self.state.as_ref().map(|v| v.view(rows.clone())),
            action: self.action.as_ref().map(|v| v.view(rows.clone())),
            behavior_prob: self.behavior_prob.as_ref().map(|v| &v[rows.clone()]),
            eval_prob: self.eval_prob.as_ref().map(|v| &v[rows.clone()]),
            terminal: self.terminal.as_ref().map(|v| &v[rows.clone()]),
        }
    }

    /// The whole of it as a view.
    pub fn as_view(&self) -> StepsView<'_> {
        self.view(0..self.len())
    }

    /// Appends rows that directly follow these in the same file.
    pub(crate) fn append(&mut self, rows: StepsView<'_>) -> bool {
        fn ext<T: Copy>(a: &mut Option<Vec<T>>, b: Option<&[T]>) -> bool {
            match (a, b) {
                (Some(a), Some(b)) => {
                    a.extend_from_slice(b);
                    true
                }
                (None, None) => true,
                _ => false,
            }
        }
        fn ext_values(a: &mut Option<Values>, b: Option<ValuesRef<'_>>) -> bool {
            match (a, b) {
                (Some(a), Some(b)) => a.extend(b),
                (None, None) => true,
                _ => false,
            }
        }
        self.episode.extend_from_slice(rows.episode);
        self.step.extend_from_slice(rows.step);
        self.reward.extend_from_slice(rows.reward);
        ext_values(&mut self.state, rows.state)
            && ext_values(&mut self.action, rows.action)
            && ext(&mut self.behavior_prob, rows.behavior_prob)
            && ext(&mut self.eval_prob, rows.eval_prob)
            && ext(&mut self.terminal, rows.terminal)
    }
}

impl<'a> StepsView<'a> {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.episode.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.episode.is_empty()
    }

    /// A copy of these rows.
    pub fn to_owned(&self) -> Steps {
        Steps {
            file: self.file,
            first_row: self.first_row,
            episode: self.episode.to_vec(),
            step: self.step.to_vec(),
            reward: self.reward.to_vec(),
            state: self.state.map(ValuesRef::to_owned),
            action: self.action.map(ValuesRef::to_owned),
            behavior_prob: self.behavior_prob.map(<[f64]>::to_vec),
            eval_prob: self.eval_prob.map(<[f64]>::to_vec),
            terminal: self.terminal.map(<[bool]>::to_vec),
        }
    }

    /// An empty [`Steps`] with the same columns, to append to.
    pub(crate) fn empty_like(&self) -> Steps {
        Steps {
            file: self.file,
            first_row: self.first_row,
            state: self.state.map(|v| v.to_owned().empty_like()),
            action: self.action.map(|v| v.to_owned().empty_like()),
            behavior_prob: self.behavior_prob.map(|_| Vec::new()),
            eval_prob: self.eval_prob.map(|_| Vec::new()),
            terminal: self.terminal.map(|_| Vec::new()),
            ..Steps::default()
        }
    }
}

/// A run of complete episodes: rows `offsets[i]..offsets[i + 1]` of `steps` are episode `i`,
/// with t = 0 at `offsets[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Episodes<'a> {
    /// The rows.
    pub steps: StepsView<'a>,
    /// Episode boundaries: `offsets[0] == 0`, `offsets.last() == steps.len()`.
    pub offsets: Vec<usize>,
}

impl<'a> Episodes<'a> {
    /// Number of episodes.
    pub fn count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Rows of episode `i`.
    pub fn range(&self, i: usize) -> Range<usize> {
        self.offsets[i]..self.offsets[i + 1]
    }

    /// Iterates over the episodes' row ranges.
    pub fn ranges(&self) -> impl Iterator<Item = Range<usize>> + '_ {
        self.offsets.windows(2).map(|w| w[0]..w[1])
    }

    /// True when episode `i` ends with a step flagged terminal (false without the column).
    pub fn ends_terminal(&self, i: usize) -> bool {
        let last = self.offsets[i + 1] - 1;
        self.steps.terminal.is_some_and(|t| t[last])
    }

    /// The episode id of episode `i`.
    pub fn episode_id(&self, i: usize) -> i64 {
        self.steps.episode[self.offsets[i]]
    }

    /// The file row of the first step of episode `i`.
    pub fn first_row_of(&self, i: usize) -> u64 {
        self.steps.first_row + self.offsets[i] as u64
    }
}
