//! Test logs: episodes of discrete (states, actions) flattened into the columns a scan gives.

use crate::io::{Episodes, StepsView, ValuesRef};

/// Episodes of discrete (states, actions), flattened into columns.
pub struct Flat {
    states: Vec<i64>,
    actions: Vec<i64>,
    episode: Vec<i64>,
    offsets: Vec<usize>,
}

impl Flat {
    /// The columns of `episodes`, each a (states, actions) pair of equal length.
    pub fn new(episodes: &[(&[i64], &[i64])]) -> Flat {
        let mut f = Flat {
            states: vec![],
            actions: vec![],
            episode: vec![],
            offsets: vec![0],
        };
        for (i, (s, a)) in episodes.iter().enumerate() {
            f.states.extend_from_slice(s);
            f.actions.extend_from_slice(a);
            f.episode.extend(std::iter::repeat_n(i as i64, s.len()));
            f.offsets.push(f.states.len());
        }
        f
    }

    /// Steps.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// The episodes as rows 0.. of file 0.
    pub fn episodes(&self) -> Episodes<'_> {
        self.episodes_at(0, 0)
    }

    /// The episodes as rows `first_row`.. of file `file`.
    pub fn episodes_at(&self, file: usize, first_row: u64) -> Episodes<'_> {
        Episodes {
            steps: StepsView {
                file,
                first_row,
                episode: &self.episode,
                step: &[],
                reward: &[],
                state: Some(ValuesRef::Discrete(&self.states)),
                action: Some(ValuesRef::Discrete(&self.actions)),
                behavior_prob: None,
                eval_prob: None,
                terminal: None,
            },
            offsets: self.offsets.clone(),
        }
    }
}
