//! The 15 controlled joints of the NAO in Section 7.4.1.1 and their position ranges.
//!
//! The leg joints of both sides and the shoulder pitch/roll joints, each position-controlled.
//! On the NAO the two hip yaw-pitch joints share one motor, so `LHipYawPitch` drives both hips'
//! yaw-pitch and there is no separate `RHipYawPitch`.

/// Number of controlled joints.
pub const NUM_JOINTS: usize = 15;

/// One controlled joint; `joint as usize` is its index in every `[f64; NUM_JOINTS]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Joint {
    /// Hip yaw-pitch, shared by both hips.
    LHipYawPitch,
    /// Left hip roll.
    LHipRoll,
    /// Left hip pitch.
    LHipPitch,
    /// Left knee pitch.
    LKneePitch,
    /// Left ankle pitch.
    LAnklePitch,
    /// Left ankle roll.
    LAnkleRoll,
    /// Right hip roll.
    RHipRoll,
    /// Right hip pitch.
    RHipPitch,
    /// Right knee pitch.
    RKneePitch,
    /// Right ankle pitch.
    RAnklePitch,
    /// Right ankle roll.
    RAnkleRoll,
    /// Left shoulder pitch.
    LShoulderPitch,
    /// Left shoulder roll.
    LShoulderRoll,
    /// Right shoulder pitch.
    RShoulderPitch,
    /// Right shoulder roll.
    RShoulderRoll,
}

/// Joint position limits in radians, (min, max), in [`Joint::ALL`] order.
///
/// Source: Aldebaran's NAO H25 documentation (doc.aldebaran.com, "NAO - Joints", body type
/// H25 V4/V5), where the ranges are given in degrees: HipYawPitch −65.62…42.44,
/// LHipRoll −21.74…45.29, HipPitch −88.00…27.73, LKneePitch −5.29…121.04,
/// LAnklePitch −68.15…52.86, LAnkleRoll −22.79…44.06, RHipRoll −45.29…21.74,
/// RKneePitch −5.90…121.47, RAnklePitch −67.97…53.40, RAnkleRoll −44.06…22.80,
/// ShoulderPitch −119.5…119.5, LShoulderRoll −18…76, RShoulderRoll −76…18.
/// Stored in degrees as documented and converted with [`deg`].
pub const JOINT_LIMITS: [(f64, f64); NUM_JOINTS] = [
    (deg(-65.62), deg(42.44)),
    (deg(-21.74), deg(45.29)),
    (deg(-88.00), deg(27.73)),
    (deg(-5.29), deg(121.04)),
    (deg(-68.15), deg(52.86)),
    (deg(-22.79), deg(44.06)),
    (deg(-45.29), deg(21.74)),
    (deg(-88.00), deg(27.73)),
    (deg(-5.90), deg(121.47)),
    (deg(-67.97), deg(53.40)),
    (deg(-44.06), deg(22.80)),
    (deg(-119.5), deg(119.5)),
    (deg(-18.0), deg(76.0)),
    (deg(-119.5), deg(119.5)),
    (deg(-76.0), deg(18.0)),
];

/// Degrees to radians, usable in constants.
pub const fn deg(d: f64) -> f64 {
    d * (std::f64::consts::PI / 180.0)
}

impl Joint {
    /// Every joint, in index order.
    pub const ALL: [Joint; NUM_JOINTS] = [
        Joint::LHipYawPitch,
        Joint::LHipRoll,
        Joint::LHipPitch,
        Joint::LKneePitch,
        Joint::LAnklePitch,
        Joint::LAnkleRoll,
        Joint::RHipRoll,
        Joint::RHipPitch,
        Joint::RKneePitch,
        Joint::RAnklePitch,
        Joint::RAnkleRoll,
        Joint::LShoulderPitch,
        Joint::LShoulderRoll,
        Joint::RShoulderPitch,
        Joint::RShoulderRoll,
    ];

    /// Index in every `[f64; NUM_JOINTS]`.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Aldebaran's name of the joint (e.g. `"LKneePitch"`).
    pub const fn name(self) -> &'static str {
        match self {
            Joint::LHipYawPitch => "LHipYawPitch",
            Joint::LHipRoll => "LHipRoll",
            Joint::LHipPitch => "LHipPitch",
            Joint::LKneePitch => "LKneePitch",
            Joint::LAnklePitch => "LAnklePitch",
            Joint::LAnkleRoll => "LAnkleRoll",
            Joint::RHipRoll => "RHipRoll",
            Joint::RHipPitch => "RHipPitch",
            Joint::RKneePitch => "RKneePitch",
            Joint::RAnklePitch => "RAnklePitch",
            Joint::RAnkleRoll => "RAnkleRoll",
            Joint::LShoulderPitch => "LShoulderPitch",
            Joint::LShoulderRoll => "LShoulderRoll",
            Joint::RShoulderPitch => "RShoulderPitch",
            Joint::RShoulderRoll => "RShoulderRoll",
        }
    }

    /// The joint called `name` (Aldebaran's spelling, exact).
    pub fn from_name(name: &str) -> Option<Joint> {
        Joint::ALL.into_iter().find(|j| j.name() == name)
    }

    /// (min, max) position in radians.
    pub const fn limits(self) -> (f64, f64) {
        JOINT_LIMITS[self as usize]
    }

    /// `q` clamped into the joint's range.
    pub fn clamp_angle(self, q: f64) -> f64 {
        let (lo, hi) = self.limits();
        q.clamp(lo, hi)
    }

    /// The same joint on the other side of the body (`LHipYawPitch` is its own mirror).
    pub const fn mirror(self) -> Joint {
        match self {
            Joint::LHipYawPitch => Joint::LHipYawPitch,
            Joint::LHipRoll => Joint::RHipRoll,
            Joint::LHipPitch => Joint::RHipPitch,
            Joint::LKneePitch => Joint::RKneePitch,
            Joint::LAnklePitch => Joint::RAnklePitch,
            Joint::LAnkleRoll => Joint::RAnkleRoll,
            Joint::RHipRoll => Joint::LHipRoll,
            Joint::RHipPitch => Joint::LHipPitch,
            Joint::RKneePitch => Joint::LKneePitch,
            Joint::RAnklePitch => Joint::LAnklePitch,
            Joint::RAnkleRoll => Joint::LAnkleRoll,
            Joint::LShoulderPitch => Joint::RShoulderPitch,
            Joint::LShoulderRoll => Joint::RShoulderRoll,
            Joint::RShoulderPitch => Joint::LShoulderPitch,
            Joint::RShoulderRoll => Joint::LShoulderRoll,
        }
    }

    /// True for roll joints, whose mirror image has the opposite sign.
    pub const fn is_roll(self) -> bool {
        matches!(
            self,
            Joint::LHipRoll
                | Joint::LAnkleRoll
                | Joint::RHipRoll
                | Joint::RAnkleRoll
                | Joint::LShoulderRoll
                | Joint::RShoulderRoll
        )
    }
}

/// Every joint's name, in index order.
pub fn joint_names() -> [&'static str; NUM_JOINTS] {
    Joint::ALL.map(Joint::name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_follow_the_declared_order() {
        for (i, j) in Joint::ALL.iter().enumerate() {
            assert_eq!(j.index(), i);
            assert_eq!(Joint::from_name(j.name()), Some(*j));
        }
        assert_eq!(Joint::from_name("RHipYawPitch"), None);
    }

    #[test]
    fn limits_match_the_documented_degrees() {
        // LKneePitch max 121.04° = 121.04 · π/180 = 2.112547 rad.
        assert!((Joint::LKneePitch.limits().1 - 2.112547).abs() < 1e-6);
        // ShoulderPitch ±119.5°.
        // −119.5 · π/180 = −2.085668 rad.
        assert!((Joint::LShoulderPitch.limits().0 + 2.085668).abs() < 1e-6);
        for j in Joint::ALL {
            let (lo, hi) = j.limits();
            assert!(lo < 0.0 && 0.0 < hi, "{} range must contain 0", j.name());
        }
    }

    #[test]
    fn mirrors_pair_up_and_roll_ranges_flip() {
        for j in Joint::ALL {
            assert_eq!(j.mirror().mirror(), j);
            if j.is_roll() && j != j.mirror() {
                let (lo, hi) = j.limits();
                let (mlo, mhi) = j.mirror().limits();
                assert!(
                    (lo + mhi).abs() < 0.02 && (hi + mlo).abs() < 0.02,
                    "{}",
                    j.name()
                );
            }
        }
    }
}
