//! The NAO's published dimensions and link masses, the defaults of every world's body.
//!
//! Source: Aldebaran's NAO H25 documentation (doc.aldebaran.com, "NAO - Links" and
//! "NAO - Masses", body type H25 V4/V5). Lengths are given there in millimetres and masses in
//! kilograms; they are written here in metres and kilograms. Only the links the reduced model
//! needs are listed; the head, neck and arm links are lumped into the torso and arm masses.

/// Standing height of the robot (m); the documentation gives 573.2 mm.
pub const HEIGHT: f64 = 0.5732;
/// Neck joint above the torso origin (m).
pub const NECK_OFFSET_Z: f64 = 0.1265;
/// Shoulder joint beside the torso origin (m).
pub const SHOULDER_OFFSET_Y: f64 = 0.098;
/// Shoulder joint above the torso origin (m).
pub const SHOULDER_OFFSET_Z: f64 = 0.100;
/// Upper arm length, shoulder to elbow (m).
pub const UPPER_ARM_LENGTH: f64 = 0.105;
/// Lower arm length, elbow to wrist (m).
pub const LOWER_ARM_LENGTH: f64 = 0.05595;
/// Hip joint beside the torso origin (m).
pub const HIP_OFFSET_Y: f64 = 0.050;
/// Hip joint below the torso origin (m).
pub const HIP_OFFSET_Z: f64 = 0.085;
/// Thigh length, hip to knee (m).
pub const THIGH_LENGTH: f64 = 0.100;
/// Tibia length, knee to ankle (m).
pub const TIBIA_LENGTH: f64 = 0.1029;
/// Ankle joint above the sole (m).
pub const FOOT_HEIGHT: f64 = 0.04519;
/// Sole length, heel to toe (m), read from the documentation's foot drawing (about 160 mm).
pub const FOOT_LENGTH: f64 = 0.160;
/// Sole width (m), read from the documentation's foot drawing (about 88 mm).
pub const FOOT_WIDTH: f64 = 0.088;
/// How far the toe reaches in front of the ankle (m); the sole spans
/// \[−(FOOT_LENGTH − FOOT_TOE), FOOT_TOE\] around the ankle in x.
pub const FOOT_TOE: f64 = 0.100;

/// Torso link mass (kg).
pub const TORSO_MASS: f64 = 1.0496;
/// Neck and head together (kg): 0.07842 + 0.60533.
pub const HEAD_MASS: f64 = 0.07842 + 0.60533;
/// One arm, shoulder to hand (kg): 0.09304 + 0.15777 + 0.06483 + 0.07761 + 0.18533.
pub const ARM_MASS: f64 = 0.09304 + 0.15777 + 0.06483 + 0.07761 + 0.18533;
/// One pelvis and hip link (kg): 0.07118 + 0.13053.
pub const PELVIS_HIP_MASS: f64 = 0.07118 + 0.13053;
/// One thigh (kg).
pub const THIGH_MASS: f64 = 0.38976;
/// One tibia (kg).
pub const TIBIA_MASS: f64 = 0.29163;
/// One ankle-pitch link and foot together (kg): 0.13415 + 0.16171.
pub const FOOT_MASS: f64 = 0.13415 + 0.16171;

/// One leg, pelvis to foot (kg).
pub const LEG_MASS: f64 = PELVIS_HIP_MASS + THIGH_MASS + TIBIA_MASS + FOOT_MASS;
/// The whole robot (kg): torso + head + 2 arms + 2 legs, about 5.25 kg (the documentation
/// rounds the complete robot, battery and shell included, to 5.3 kg).
pub const TOTAL_MASS: f64 = TORSO_MASS + HEAD_MASS + 2.0 * ARM_MASS + 2.0 * LEG_MASS;

/// Leg length with straight knees, hip joint to sole (m).
pub const LEG_LENGTH: f64 = THIGH_LENGTH + TIBIA_LENGTH + FOOT_HEIGHT;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masses_add_up_to_the_published_total() {
        // 1.0496 + 0.68375 + 2·0.57858 + 2·1.17896 = 5.24843 kg.
        assert!((TOTAL_MASS - 5.24843).abs() < 1e-9);
        assert!((TOTAL_MASS - 5.3).abs() < 0.1);
    }

    #[test]
    fn straight_leg_and_torso_reach_the_published_height() {
        // Sole to hip 0.24809 m, hip to torso origin 0.085, torso to neck 0.1265, and a head of
        // about 0.11 m: 0.57 m in all.
        let to_neck = LEG_LENGTH + HIP_OFFSET_Z + NECK_OFFSET_Z;
        assert!((to_neck - 0.45959).abs() < 1e-9);
        assert!(HEIGHT - to_neck > 0.08 && HEIGHT - to_neck < 0.14);
    }
}
