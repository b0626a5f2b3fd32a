//! The command delay stage: a joint acts on the command it received `steps` control cycles ago.
//!
//! # Formula
//! u_t = c_{t−d}, with d = `steps`; before d commands have arrived the line repeats the value it
//! was filled with (the joint's position at reset). Off: d = 0 (u_t = c_t).

/// The longest delay a world may set, in control cycles (80 ms at 100 Hz).
pub const MAX_DELAY_STEPS: usize = 8;

/// The delay line's contents: the last [`MAX_DELAY_STEPS`] commands, a ring buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelayLine {
    buf: [f64; MAX_DELAY_STEPS],
    head: usize,
}

impl DelayLine {
    /// A line that has held `value` forever.
    pub fn filled(value: f64) -> Self {
        DelayLine {
            buf: [value; MAX_DELAY_STEPS],
            head: 0,
        }
    }

    /// Pushes the command `c_t` and returns `c_{t−steps}` (`steps` ≤ [`MAX_DELAY_STEPS`];
    /// larger values are clamped).
    pub fn push(&mut self, command: f64, steps: usize) -> f64 {
        if steps == 0 {
            self.buf[self.head] = command;
            self.head = (self.head + 1) % MAX_DELAY_STEPS;
            return command;
        }
        let d = steps.min(MAX_DELAY_STEPS);
        // The slot written d pushes ago is `head − d`; with d = MAX it is the slot overwritten now.
        let out = self.buf[(self.head + MAX_DELAY_STEPS - d) % MAX_DELAY_STEPS];
        self.buf[self.head] = command;
        self.head = (self.head + 1) % MAX_DELAY_STEPS;
        out
    }

    /// The commands in the line, oldest first (for logging and replay).
    pub fn history(&self) -> [f64; MAX_DELAY_STEPS] {
        std::array::from_fn(|i| self.buf[(self.head + i) % MAX_DELAY_STEPS])
    }

    /// A line holding `history` (oldest first), as returned by [`DelayLine::history`].
    pub fn from_history(history: [f64; MAX_DELAY_STEPS]) -> Self {
        DelayLine {
            buf: history,
            head: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_through_delay_d_arrives_d_steps_late() {
        for d in 0..=MAX_DELAY_STEPS {
            let mut line = DelayLine::filled(0.0);
            let out: Vec<f64> = (0..12).map(|_| line.push(1.0, d)).collect();
            for (t, &u) in out.iter().enumerate() {
                assert_eq!(u, if t >= d { 1.0 } else { 0.0 }, "d = {d}, t = {t}");
            }
        }
    }

    #[test]
    fn history_round_trips_and_replays_the_same_outputs() {
        let mut a = DelayLine::filled(0.5);
        for t in 0..5 {
            a.push(t as f64, 3);
        }
        let mut b = DelayLine::from_history(a.history());
        for t in 5..15 {
            assert_eq!(a.push(t as f64, 3), b.push(t as f64, 3));
        }
        // Oldest first: after pushing 0..=14 the line holds 7..=14.
        assert_eq!(a.history()[0], 7.0);
        assert_eq!(a.history()[MAX_DELAY_STEPS - 1], 14.0);
    }
}
