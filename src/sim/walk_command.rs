//! Walk commands and their limits: the ellipsoid on (forward, left, turn) and the per-step rate
//! limits of the UNSW walk engine (Section 7.4.1.4, Table 7.1's max and max-change parameters).

use super::walk_params::WalkParams;

/// A walk command: forward and sideways speed (m/s) and turn rate (rad/s, positive to the left).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WalkCommand {
    /// Forward speed (m/s).
    pub forward: f64,
    /// Speed to the left (m/s).
    pub left: f64,
    /// Turn rate to the left (rad/s).
    pub turn: f64,
}

impl WalkCommand {
    /// Walking straight ahead at `speed` m/s.
    pub fn forward(speed: f64) -> WalkCommand {
        WalkCommand {
            forward: speed,
            ..WalkCommand::default()
        }
    }

    pub(crate) fn to_array(self) -> [f64; 3] {
        [self.forward, self.left, self.turn]
    }

    pub(crate) fn from_array([forward, left, turn]: [f64; 3]) -> WalkCommand {
        WalkCommand {
            forward,
            left,
            turn,
        }
    }

    pub(crate) fn is_zero(self) -> bool {
        self.to_array().iter().all(|c| *c == 0.0)
    }
}

/// `c` scaled toward zero onto the command ellipsoid when it lies outside it.
///
/// # Formula
/// e = (f/F)² + (l/L)² + (t/Θ)² with F, L, Θ = max forward, max left, max turn;
/// c / √e when e > 1, else c (Table 7.1's three maxima as the ellipsoid's semi-axes).
pub fn clip_to_ellipsoid(c: WalkCommand, p: &WalkParams) -> WalkCommand {
    let axes = [p.max_forward, p.max_left, p.max_turn];
    let v = c.to_array();
    let e: f64 = v.iter().zip(&axes).map(|(x, a)| (x / a).powi(2)).sum();
    if e > 1.0 {
        WalkCommand::from_array(v.map(|x| x / e.sqrt()))
    } else {
        c
    }
}

/// The command one step after `current` on the way to `target`: the furthest point of the
/// segment between them that changes no component by more than its max change.
///
/// Moving along the segment keeps the command inside the (convex) ellipsoid when both ends are.
///
/// # Formula
/// λ = min(1, min_i Δ_i / |target_i − current_i|) with Δ = (max forward change, max left change,
/// max turn change); next = current + λ·(target − current).
pub fn rate_limit(current: WalkCommand, target: WalkCommand, p: &WalkParams) -> WalkCommand {
    let limits = [p.max_forward_change, p.max_left_change, p.max_turn_change];
    let (c, t) = (current.to_array(), target.to_array());
    let lambda = (0..3)
        .map(|i| {
            let gap = (t[i] - c[i]).abs();
            if gap > limits[i] {
                limits[i] / gap
            } else {
                1.0
            }
        })
        .fold(1.0, f64::min);
    WalkCommand::from_array([0, 1, 2].map(|i| c[i] + lambda * (t[i] - c[i])))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    const P: WalkParams = crate::sim::walk_params::INITIAL;

    pub(crate) fn cmd(forward: f64, left: f64, turn: f64) -> WalkCommand {
        WalkCommand {
            forward,
            left,
            turn,
        }
    }

    pub(crate) fn close(a: WalkCommand, b: WalkCommand) -> bool {
        let (a, b) = (a.to_array(), b.to_array());
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn ellipsoid_clip_scales_outside_commands_onto_the_surface() {
        // Inside: (0.15/0.3)² = 0.25 ≤ 1, unchanged.
        assert_eq!(
            clip_to_ellipsoid(cmd(0.15, 0.0, 0.0), &P),
            cmd(0.15, 0.0, 0.0)
        );
        // (0.6/0.3)² = 4 → halved.
        assert!(close(
            clip_to_ellipsoid(cmd(0.6, 0.0, 0.0), &P),
            cmd(0.3, 0.0, 0.0)
        ));
        // (0.3/0.3)² + (0.2/0.2)² = 2 → divided by √2: (0.212132, 0.141421, 0).
        let c = clip_to_ellipsoid(cmd(0.3, 0.2, 0.0), &P);
        assert!(close(c, cmd(0.21213203435596423, 0.1414213562373095, 0.0)));
        let c = clip_to_ellipsoid(cmd(-1.0, 0.5, -3.0), &P);
        let e = (c.forward / 0.3).powi(2) + (c.left / 0.2).powi(2) + (c.turn / 0.87).powi(2);
        assert!((e - 1.0).abs() < 1e-12 && c.forward < 0.0 && c.turn < 0.0);
    }

    #[test]
    fn rate_limit_takes_the_largest_allowed_step_along_the_segment() {
        // 0 → (0.3, 0, 0): λ = 0.15/0.3 = 0.5.
        assert!(close(
            rate_limit(cmd(0.0, 0.0, 0.0), cmd(0.3, 0.0, 0.0), &P),
            cmd(0.15, 0.0, 0.0)
        ));
        // 0 → (0.3, 0.2, 0.8): λ = min(0.15/0.3, 0.2/0.2, 0.8/0.8) = 0.5 → (0.15, 0.1, 0.4).
        assert!(close(
            rate_limit(cmd(0.0, 0.0, 0.0), cmd(0.3, 0.2, 0.8), &P),
            cmd(0.15, 0.1, 0.4)
        ));
        // Within every limit: straight to the target.
        assert!(close(
            rate_limit(cmd(0.2, 0.0, 0.0), cmd(0.3, 0.1, 0.0), &P),
            cmd(0.3, 0.1, 0.0)
        ));
    }
}
