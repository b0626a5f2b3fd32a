//! Logged joint trajectories and the model inputs GAT builds from them: a short history of
//! joint positions and commands as the estimate of the state (Section 7.4.1.1).
//!
//! # Formula
//! With J joints, positions x_t ∈ ℝᴶ, commands (desired positions) a_t ∈ ℝᴶ and a history of
//! k ≥ 1 steps, the window at step t is
//! w_t = (x_t, x_{t−1}, …, x_{t−k+1}, a_{t−1}, …, a_{t−k+1}) ∈ ℝ^{(2k−1)J},
//! with x_{t−i} = x_0 and a_{t−i} = x_0 before the episode starts (at rest, commanded to stay).
//! The forward model f reads (w_t, a_t) and predicts Δx_t = x_{t+1} − x_t; the inverse model
//! f_sim⁻¹ reads (w_t, Δx_t) and predicts a_t. Both inputs have 2kJ entries.

use crate::error::{Error, Result};

/// Episodes of joint positions and commands: per episode T commands and T + 1 positions.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointLog {
    joints: usize,
    /// Row-major positions of all episodes, T_e + 1 rows each.
    positions: Vec<f64>,
    /// Row-major commands of all episodes, T_e rows each.
    commands: Vec<f64>,
    /// T_e of each episode.
    lengths: Vec<usize>,
}

impl JointLog {
    /// An empty log of `joints` joints.
    pub fn new(joints: usize) -> Self {
        JointLog {
            joints,
            ..JointLog::default()
        }
    }

    /// J.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// Episodes held.
    pub fn episodes(&self) -> usize {
        self.lengths.len()
    }

    /// Transitions held (Σ T_e).
    pub fn transitions(&self) -> usize {
        self.lengths.iter().sum()
    }

    /// Appends one episode: `positions` x_0 … x_T ((T + 1)·J values) and `commands`
    /// a_0 … a_{T−1} (T·J values).
    ///
    /// # Errors
    /// A usage error for lengths that do not fit J, no transition, or a non-finite value.
    pub fn push(&mut self, positions: &[f64], commands: &[f64]) -> Result<()> {
        let j = self.joints;
        if j == 0 || commands.is_empty() || !commands.len().is_multiple_of(j) {
            return Err(Error::usage(format!(
                "an episode of {} command values does not fit {j} joints",
                commands.len()
            )));
        }
        let t = commands.len() / j;
        if positions.len() != (t + 1) * j {
            return Err(Error::usage(format!(
                "{t} commands of {j} joints need {} position values, got {}",
                (t + 1) * j,
                positions.len()
            )));
        }
        if positions.iter().chain(commands).any(|v| !v.is_finite()) {
            return Err(Error::usage("joint positions and commands must be finite"));
        }
        self.positions.extend_from_slice(positions);
        self.commands.extend_from_slice(commands);
        self.lengths.push(t);
        Ok(())
    }

    /// Appends every episode of `other`.
    ///
    /// # Errors
    /// A usage error when `other` has a different number of joints.
    pub fn extend(&mut self, other: &JointLog) -> Result<()> {
        if other.joints != self.joints {
            return Err(Error::usage(format!(
                "a log of {} joints cannot join one of {}",
                other.joints, self.joints
            )));
        }
        self.positions.extend_from_slice(&other.positions);
        self.commands.extend_from_slice(&other.commands);
        self.lengths.extend_from_slice(&other.lengths);
        Ok(())
    }

    /// Episode `e`: its positions and commands.
    pub fn episode(&self, e: usize) -> (&[f64], &[f64]) {
        let j = self.joints;
        let before: usize = self.lengths[..e].iter().sum();
        let t = self.lengths[e];
        let p0 = (before + e) * j;
        let c0 = before * j;
        (
            &self.positions[p0..p0 + (t + 1) * j],
            &self.commands[c0..c0 + t * j],
        )
    }
}

/// The window w_t of the module docs for one step, from the positions x_0 … x_t and commands
/// a_0 … a_{t−1} seen so far (`positions` holds at least x_0).
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    joints: usize,
    steps: usize,
    /// x_t, x_{t−1}, …, x_{t−k+1}, then a_{t−1}, …, a_{t−k+1}.
    window: Vec<f64>,
}

impl History {
    /// The window at t = 0 of an episode that starts at `start` = x_0, with k = `steps`.
    ///
    /// # Errors
    /// A usage error for k = 0 or no joint.
    pub fn new(start: &[f64], steps: usize) -> Result<Self> {
        if steps == 0 || start.is_empty() {
            return Err(Error::usage(
                "a joint history needs at least one step and one joint",
            ));
        }
        let j = start.len();
        let mut window = Vec::with_capacity((2 * steps - 1) * j);
        for _ in 0..2 * steps - 1 {
            window.extend_from_slice(start);
        }
        Ok(History {
            joints: j,
            steps,
            window,
        })
    }

    /// J.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// k.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// x_t.
    pub fn position(&self) -> &[f64] {
        &self.window[..self.joints]
    }

    /// w_t.
    pub fn window(&self) -> &[f64] {
        &self.window
    }

    /// Moves to t + 1 after command a_t led to position x_{t+1}.
    pub fn advance(&mut self, command: &[f64], next: &[f64]) {
        let (j, k) = (self.joints, self.steps);
        let (xs, cs) = self.window.split_at_mut(k * j);
        if k > 1 {
            xs.copy_within(..(k - 1) * j, j);
            cs.copy_within(..(k - 2) * j, j);
            cs[..j].copy_from_slice(command);
        }
        xs[..j].copy_from_slice(next);
    }
}

/// Supervised pairs for a model: inputs (2kJ a row) and targets (J a row), with each row's
/// episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Samples {
    /// Input length.
    pub inputs_dim: usize,
    /// Target length.
    pub targets_dim: usize,
    /// Row-major inputs.
    pub inputs: Vec<f64>,
    /// Row-major targets.
    pub targets: Vec<f64>,
    /// The episode of each row.
    pub episode: Vec<u64>,
}

impl Samples {
    /// Rows.
    pub fn len(&self) -> usize {
        self.episode.len()
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.episode.is_empty()
    }

    /// Row `i`: input and target.
    pub fn row(&self, i: usize) -> (&[f64], &[f64]) {
        (
            &self.inputs[i * self.inputs_dim..(i + 1) * self.inputs_dim],
            &self.targets[i * self.targets_dim..(i + 1) * self.targets_dim],
        )
    }
}

/// Which model the samples are for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// f: (w_t, a_t) → Δx_t.
    Forward,
    /// f⁻¹: (w_t, Δx_t) → a_t.
    Inverse,
}

/// The width of a sample's input for `joints` joints and a history of `steps`: the window
/// w_t ((2k − 1)·J values) and the command or change (J).
pub fn input_width(joints: usize, steps: usize) -> usize {
    2 * steps * joints
}

/// The samples of every transition of `log` with a history of `steps` (module docs).
///
/// # Errors
/// A usage error for k = 0 or an empty log.
pub fn samples(log: &JointLog, steps: usize, direction: Direction) -> Result<Samples> {
    let j = log.joints();
    if log.episodes() == 0 {
        return Err(Error::usage("no joint trajectories to fit a model on"));
    }
    let mut out = Samples {
        inputs_dim: input_width(j, steps),
        targets_dim: j,
        ..Samples::default()
    };
    let mut delta = vec![0.0; j];
    for e in 0..log.episodes() {
        let (pos, cmd) = log.episode(e);
        let mut history = History::new(&pos[..j], steps)?;
        for (t, a) in cmd.chunks_exact(j).enumerate() {
            let next = &pos[(t + 1) * j..(t + 2) * j];
            delta
                .iter_mut()
                .zip(next.iter().zip(history.position()))
                .for_each(|(d, (n, x))| *d = n - x);
            out.inputs.extend_from_slice(history.window());
            let (input_tail, target) = match direction {
                Direction::Forward => (a, &delta[..]),
                Direction::Inverse => (&delta[..], a),
            };
            out.inputs.extend_from_slice(input_tail);
            out.targets.extend_from_slice(target);
            out.episode.push(e as u64);
            history.advance(a, next);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_shift_and_pad_with_the_start() {
        // J = 1, k = 2: w_t = (x_t, x_{t−1}, a_{t−1}), padded with x_0 = 5.
        let mut h = History::new(&[5.0], 2).unwrap();
        assert_eq!(h.window(), &[5.0, 5.0, 5.0]);
        h.advance(&[7.0], &[6.0]);
        assert_eq!(h.window(), &[6.0, 5.0, 7.0]);
        h.advance(&[8.0], &[6.5]);
        assert_eq!(h.window(), &[6.5, 6.0, 8.0]);
        // k = 1: the window is x_t alone.
        let mut h = History::new(&[1.0, 2.0], 1).unwrap();
        h.advance(&[9.0, 9.0], &[3.0, 4.0]);
        assert_eq!(h.window(), &[3.0, 4.0]);
        assert!(History::new(&[1.0], 0).is_err());
    }

    #[test]
    fn extending_a_log_appends_its_episodes_whole() {
        let mut log = JointLog::new(1);
        log.push(&[0.0, 1.0], &[2.0]).unwrap();
        let mut other = JointLog::new(1);
        other.push(&[5.0, 6.0, 7.0], &[8.0, 9.0]).unwrap();
        log.extend(&other).unwrap();
        assert_eq!((log.episodes(), log.transitions()), (2, 3));
        assert_eq!(log.episode(0), (&[0.0, 1.0][..], &[2.0][..]));
        assert_eq!(log.episode(1), (&[5.0, 6.0, 7.0][..], &[8.0, 9.0][..]));
        assert!(log.extend(&JointLog::new(2)).is_err());
        assert_eq!(log.episodes(), 2);
    }

    #[test]
    fn samples_of_a_hand_written_episode() {
        // J = 1, k = 2; x = 0, 1, 3; a = 2, 4.
        let mut log = JointLog::new(1);
        log.push(&[0.0, 1.0, 3.0], &[2.0, 4.0]).unwrap();
        let f = samples(&log, 2, Direction::Forward).unwrap();
        // t = 0: w = (0, 0, 0), a = 2 → Δx = 1; t = 1: w = (1, 0, 2), a = 4 → Δx = 2.
        assert_eq!(f.inputs, vec![0.0, 0.0, 0.0, 2.0, 1.0, 0.0, 2.0, 4.0]);
        assert_eq!(f.targets, vec![1.0, 2.0]);
        let inv = samples(&log, 2, Direction::Inverse).unwrap();
        assert_eq!(inv.inputs, vec![0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 2.0, 2.0]);
        assert_eq!(inv.targets, vec![2.0, 4.0]);
        assert_eq!(inv.row(1), (&[1.0, 0.0, 2.0, 2.0][..], &[4.0][..]));
    }

    #[test]
    fn logs_check_their_episodes() {
        let mut log = JointLog::new(2);
        assert!(log.push(&[0.0; 4], &[0.0; 3]).is_err());
        assert!(log.push(&[0.0; 5], &[0.0; 2]).is_err());
        assert!(log.push(&[0.0; 2], &[]).is_err());
        assert!(log.push(&[0.0, 0.0, f64::NAN, 0.0], &[0.0; 2]).is_err());
        log.push(&[0.0; 6], &[1.0; 4]).unwrap();
        log.push(&[2.0; 4], &[3.0; 2]).unwrap();
        assert_eq!((log.episodes(), log.transitions()), (2, 3));
        assert_eq!(log.episode(1), (&[2.0; 4][..], &[3.0; 2][..]));
        assert!(samples(&JointLog::new(2), 1, Direction::Forward).is_err());
    }
}
