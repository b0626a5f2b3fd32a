//! World files (`schemas/world.schema.json`): every constant of the simulator and every
//! actuator effect per joint, and the bundled worlds `sim`, `real`, `real-arm` (`real`
//! with shoulder pitches that fall 10% short of their commands, the Arm Control task's M) and
//! `real-loaded` (`real` whose joints carry the body's weight, [`super::gravity_load`], on
//! leg servos stiff enough to hold it).
//!
//! A world file gives one `actuator` for every joint and, under `joints`, per-joint overrides
//! of any of its fields (by Aldebaran's joint name); the loaded [`World`] holds the resolved
//! parameters of all 15 joints. Writing a world back lists every joint that differs from the
//! default in full, so a written world reads back to the same value.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::actuator::{ActuatorParams, MAX_DELAY_STEPS};
use super::joints::{Joint, NUM_JOINTS};
use crate::error::{Error, Location, Result};

/// The torso link's mass placement (a world's body parameter shifts).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorsoParams {
    /// Forward offset of the torso's centre of mass (m).
    pub com_x: f64,
    /// Height of the torso's centre of mass above the torso origin (m).
    pub com_z: f64,
    /// Extra mass at the torso's centre of mass (kg).
    pub payload: f64,
}

/// The ground.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundParams {
    /// Foot–ground friction coefficient μ.
    pub friction: f64,
    /// Sole height (m) under which a foot counts as touching the ground.
    pub contact_height: f64,
}

/// The gyroscope.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroParams {
    /// Standard deviation of its Gaussian noise (rad/s).
    pub noise_std: f64,
    /// Constant bias (forward–backward, side-to-side) (rad/s).
    pub bias: [f64; 2],
}

impl GyroParams {
    /// The reading's mean for the torso's pitch and roll rates `rate`: the rate plus the bias
    /// (the noise is drawn on top).
    pub fn mean_reading(&self, rate: [f64; 2]) -> [f64; 2] {
        [rate[0] + self.bias[0], rate[1] + self.bias[1]]
    }
}

/// When the robot has fallen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FallParams {
    /// Torso tilt (rad) beyond which it has fallen.
    pub max_tilt: f64,
    /// Tipping displacement of the centre of mass beyond a foot's edge (m) at which it has
    /// fallen.
    pub max_tip: f64,
}

/// The body's give between the joints and the ground ([`super::compliance`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComplianceParams {
    /// Natural frequency (Hz) with which the centre of mass that loads the soles follows the
    /// joints' motion; 0 (off): a rigid body, the kinematic centre of mass itself.
    pub natural_frequency: f64,
}

/// What the joints carry besides their own motion ([`super::gravity_load`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadParams {
    /// The share of gravity's static torque every joint feels: 1 the body's weight, 0 (off,
    /// the default) joints that do not feel it.
    pub gravity: f64,
}

impl LoadParams {
    fn is_off(&self) -> bool {
        *self == LoadParams::default()
    }
}

/// A world: the simulator's constants and every joint's actuator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "WorldFile", into = "WorldFile")]
pub struct World {
    /// Its name.
    pub name: String,
    /// What it stands for.
    pub description: String,
    /// Control cycle Δt (s): 0.01 on the NAO.
    pub control_dt: f64,
    /// Integration sub-steps per control cycle.
    pub substeps: usize,
    /// Standard deviation of the joints' angles at reset around the standing pose (rad).
    pub reset_noise: f64,
    /// The torso's mass placement.
    pub torso: TorsoParams,
    /// The ground.
    pub ground: GroundParams,
    /// The gyroscope.
    pub gyro: GyroParams,
    /// When the robot has fallen.
    pub fall: FallParams,
    /// The body's compliance.
    pub compliance: ComplianceParams,
    /// The joints' load.
    pub load: LoadParams,
    /// The actuator every joint has unless overridden.
    pub actuator: ActuatorParams,
    /// Every joint's actuator, in [`Joint::ALL`] order.
    pub joints: [ActuatorParams; NUM_JOINTS],
}

/// A world as written in a file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WorldFile {
    name: String,
    #[serde(default)]
    description: String,
    control_dt: f64,
    substeps: usize,
    reset_noise: f64,
    torso: TorsoParams,
    ground: GroundParams,
    gyro: GyroParams,
    fall: FallParams,
    #[serde(default)]
    compliance: ComplianceParams,
    #[serde(default, skip_serializing_if = "LoadParams::is_off")]
    load: LoadParams,
    actuator: ActuatorParams,
    #[serde(default)]
    joints: BTreeMap<String, serde_json::Map<String, serde_json::Value>>,
}

/// The bundled worlds' names.
pub const BUNDLED: [&str; 4] = ["sim", "real", "real-arm", "real-loaded"];

const SIM_JSON: &str = include_str!("../../sample_data/worlds/sim.json");
const REAL_JSON: &str = include_str!("../../sample_data/worlds/real.json");
const REAL_ARM_JSON: &str = include_str!("../../sample_data/worlds/real-arm.json");
const REAL_LOADED_JSON: &str = include_str!("../../sample_data/worlds/real-loaded.json");

impl World {
    /// The bundled world `name` (one of [`BUNDLED`]).
    ///
    /// # Errors
    /// A usage error for any other name.
    pub fn bundled(name: &str) -> Result<World> {
        let text = match name {
            "sim" => SIM_JSON,
            "real" => REAL_JSON,
            "real-arm" => REAL_ARM_JSON,
            "real-loaded" => REAL_LOADED_JSON,
            other => {
                return Err(Error::usage(format!(
                    "unknown world {other:?}: the bundled worlds are {BUNDLED:?}, or give a \
                     world file"
                )));
            }
        };
        World::from_json(text, Path::new(&format!("<bundled world {name}>")))
    }

    /// A bundled world by name, or else a world file at that path.
    ///
    /// # Errors
    /// A usage error naming the bundled worlds when there is no such file; otherwise as
    /// [`World::read`].
    pub fn named_or_read(name_or_path: &str) -> Result<World> {
        let path = Path::new(name_or_path);
        if BUNDLED.contains(&name_or_path) {
            World::bundled(name_or_path)
        } else if !path.exists() {
            Err(Error::usage(format!(
                "{name_or_path}: neither a bundled world ({}) nor a world file",
                BUNDLED.join(", ")
            )))
        } else {
            World::read(path)
        }
    }

    /// Reads a world file (JSON).
    ///
    /// # Errors
    /// An I/O error when the file cannot be read; a data error naming the file and the field
    /// when it is not a valid world.
    pub fn read(path: &Path) -> Result<World> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        World::from_json(&text, path)
    }

    /// Parses a world from JSON text; `origin` names it in errors.
    ///
    /// # Errors
    /// A data error naming `origin` and the field that is missing, unknown or out of range.
    pub fn from_json(text: &str, origin: &Path) -> Result<World> {
        serde_json::from_str(text)
            .map_err(|e| Error::data(Location::file(origin), format!("not a valid world: {e}")))
    }

    /// The world as pretty JSON.
    ///
    /// # Errors
    /// An internal error if serialization fails (it cannot for a valid world).
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|e| Error::Internal(e.to_string()))
    }

    /// The actuator of `joint`.
    pub fn joint(&self, joint: Joint) -> &ActuatorParams {
        &self.joints[joint.index()]
    }
}

/// Checks that `value` satisfies `ok`, naming the field otherwise.
fn check(field: &str, value: f64, ok: bool, want: &str) -> std::result::Result<(), String> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(format!("field {field} must be {want}, got {value}"))
    }
}

fn check_actuator(at: &str, a: &ActuatorParams) -> std::result::Result<(), String> {
    let s = &a.servo;
    check(&format!("{at}.gain"), a.gain, a.gain > 0.0, "> 0")?;
    check(&format!("{at}.offset"), a.offset, true, "finite")?;
    if a.delay_steps > MAX_DELAY_STEPS {
        return Err(format!(
            "field {at}.delay_steps must be at most {MAX_DELAY_STEPS}, got {}",
            a.delay_steps
        ));
    }
    check(
        &format!("{at}.lag_time_constant"),
        a.lag_time_constant,
        a.lag_time_constant >= 0.0,
        ">= 0 (0: off)",
    )?;
    if let Some(r) = a.max_rate {
        check(&format!("{at}.max_rate"), r, r > 0.0, "> 0 or null (off)")?;
    }
    check(&format!("{at}.servo.kp"), s.kp, s.kp > 0.0, "> 0")?;
    check(&format!("{at}.servo.kd"), s.kd, s.kd >= 0.0, ">= 0")?;
    check(
        &format!("{at}.servo.inertia"),
        s.inertia,
        s.inertia > 0.0,
        "> 0",
    )?;
    check(
        &format!("{at}.servo.max_torque"),
        s.max_torque,
        s.max_torque > 0.0,
        "> 0",
    )?;
    check(
        &format!("{at}.servo.stiffness"),
        s.stiffness,
        s.stiffness > 0.0 && s.stiffness <= 1.0,
        "in (0, 1]",
    )?;
    check(
        &format!("{at}.servo.viscous"),
        s.viscous,
        s.viscous >= 0.0,
        ">= 0",
    )?;
    check(
        &format!("{at}.servo.coulomb"),
        s.coulomb,
        s.coulomb >= 0.0,
        ">= 0",
    )?;
    check(
        &format!("{at}.backlash"),
        a.backlash,
        a.backlash >= 0.0,
        ">= 0",
    )?;
    check(
        &format!("{at}.heat_drift"),
        a.heat_drift,
        a.heat_drift >= 0.0,
        ">= 0",
    )?;
    check(
        &format!("{at}.heat_time_constant"),
        a.heat_time_constant,
        a.heat_time_constant > 0.0,
        "> 0",
    )
}

impl TryFrom<WorldFile> for World {
    type Error = String;

    fn try_from(f: WorldFile) -> std::result::Result<World, String> {
        check("control_dt", f.control_dt, f.control_dt > 0.0, "> 0")?;
        if !(1..=1000).contains(&f.substeps) {
            return Err(format!(
                "field substeps must be in 1..=1000, got {}",
                f.substeps
            ));
        }
        check("reset_noise", f.reset_noise, f.reset_noise >= 0.0, ">= 0")?;
        check("torso.com_x", f.torso.com_x, true, "finite")?;
        check("torso.com_z", f.torso.com_z, true, "finite")?;
        check(
            "torso.payload",
            f.torso.payload,
            f.torso.payload >= 0.0,
            ">= 0",
        )?;
        check(
            "ground.friction",
            f.ground.friction,
            f.ground.friction > 0.0,
            "> 0",
        )?;
        check(
            "ground.contact_height",
            f.ground.contact_height,
            f.ground.contact_height > 0.0,
            "> 0",
        )?;
        check(
            "gyro.noise_std",
            f.gyro.noise_std,
            f.gyro.noise_std >= 0.0,
            ">= 0",
        )?;
        check("gyro.bias", f.gyro.bias[0] + f.gyro.bias[1], true, "finite")?;
        check(
            "fall.max_tilt",
            f.fall.max_tilt,
            f.fall.max_tilt > 0.0,
            "> 0",
        )?;
        check("fall.max_tip", f.fall.max_tip, f.fall.max_tip > 0.0, "> 0")?;
        let nf = f.compliance.natural_frequency;
        check(
            "compliance.natural_frequency",
            nf,
            nf >= 0.0,
            ">= 0 (0: off, a rigid body)",
        )?;
        check(
            "load.gravity",
            f.load.gravity,
            (0.0..=1.0).contains(&f.load.gravity),
            "in [0, 1] (0: off)",
        )?;
        check_actuator("actuator", &f.actuator)?;
        let base = serde_json::to_value(f.actuator).map_err(|e| e.to_string())?;
        let mut joints = [f.actuator; NUM_JOINTS];
        for (name, fields) in &f.joints {
            let joint = Joint::from_name(name).ok_or_else(|| {
                let names = super::joints::joint_names();
                format!("field joints.{name}: no such joint (the joints are {names:?})")
            })?;
            let mut merged = base.clone();
            merge(&mut merged, fields);
            let params: ActuatorParams =
                serde_json::from_value(merged).map_err(|e| format!("field joints.{name}: {e}"))?;
            check_actuator(&format!("joints.{name}"), &params)?;
            joints[joint.index()] = params;
        }
        Ok(World {
            name: f.name,
            description: f.description,
            control_dt: f.control_dt,
            substeps: f.substeps,
            reset_noise: f.reset_noise,
            torso: f.torso,
            ground: f.ground,
            gyro: f.gyro,
            fall: f.fall,
            compliance: f.compliance,
            load: f.load,
            actuator: f.actuator,
            joints,
        })
    }
}

/// Writes `fields` over `base`, recursing into objects (so `{"servo": {"kp": 5}}` changes
/// only k_p).
fn merge(base: &mut serde_json::Value, fields: &serde_json::Map<String, serde_json::Value>) {
    let serde_json::Value::Object(obj) = base else {
        return;
    };
    for (k, v) in fields {
        match (obj.get_mut(k), v) {
            (Some(target), serde_json::Value::Object(sub)) if target.is_object() => {
                merge(target, sub)
            }
            _ => {
                obj.insert(k.clone(), v.clone());
            }
        }
    }
}

impl From<World> for WorldFile {
    fn from(w: World) -> WorldFile {
        let joints = Joint::ALL
            .iter()
            .filter(|j| w.joints[j.index()] != w.actuator)
            .filter_map(|j| match serde_json::to_value(w.joints[j.index()]) {
                Ok(serde_json::Value::Object(m)) => Some((j.name().to_string(), m)),
                _ => None,
            })
            .collect();
        WorldFile {
            name: w.name,
            description: w.description,
            control_dt: w.control_dt,
            substeps: w.substeps,
            reset_noise: w.reset_noise,
            torso: w.torso,
            ground: w.ground,
            gyro: w.gyro,
            fall: w.fall,
            compliance: w.compliance,
            load: w.load,
            actuator: w.actuator,
            joints,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::actuator::Servo;
    use crate::sim::kinematics::LEGS;

    #[test]
    fn bundled_worlds_load_and_round_trip() {
        for name in BUNDLED {
            let w = World::bundled(name).unwrap();
            assert_eq!(w.name, name);
            let back = World::from_json(&w.to_json().unwrap(), Path::new("x")).unwrap();
            assert_eq!(back, w);
        }
        assert!(World::bundled("gazebo").unwrap_err().is_usage());
    }

    #[test]
    fn real_arm_is_real_with_shoulder_pitches_that_fall_short() {
        let (real, arm) = (
            World::bundled("real").unwrap(),
            World::bundled("real-arm").unwrap(),
        );
        for joint in Joint::ALL {
            let (r, a) = (real.joint(joint), arm.joint(joint));
            if matches!(joint, Joint::LShoulderPitch | Joint::RShoulderPitch) {
                assert_eq!((r.gain, a.gain), (0.97, 1.1), "{joint:?}");
                assert_eq!(&ActuatorParams { gain: r.gain, ..*a }, r, "{joint:?}");
            } else {
                assert_eq!(a, r, "{joint:?}");
            }
        }
        let without_joints = |w: &World| World {
            name: String::new(),
            description: String::new(),
            joints: [w.actuator; NUM_JOINTS],
            ..w.clone()
        };
        assert_eq!(without_joints(&arm), without_joints(&real));
    }

    #[test]
    fn real_loaded_is_real_with_the_load_on_and_stiffer_stronger_legs() {
        let (real, loaded) = (
            World::bundled("real").unwrap(),
            World::bundled("real-loaded").unwrap(),
        );
        assert_eq!((real.load.gravity, loaded.load.gravity), (0.0, 1.0));
        for joint in Joint::ALL {
            let (r, l) = (real.joint(joint), loaded.joint(joint));
            let leg = LEGS.iter().flatten().any(|&j| j == joint);
            if leg {
                assert_eq!((l.servo.kp, l.servo.max_torque), (40.0, 5.0), "{joint:?}");
                // k_d scaled with k_p: the same time constant k_d/k_p as `real`'s, to 1%.
                let ratio = l.servo.time_constant() / r.servo.time_constant();
                assert!((ratio - 1.0).abs() < 0.01, "{joint:?}: {ratio}");
                let servo = Servo {
                    kp: r.servo.kp,
                    kd: r.servo.kd,
                    max_torque: r.servo.max_torque,
                    ..l.servo
                };
                assert_eq!(&ActuatorParams { servo, ..*l }, r, "{joint:?}");
            } else {
                assert_eq!(l, r, "{joint:?}");
            }
        }
        let unloaded = World {
            name: real.name.clone(),
            description: real.description.clone(),
            load: LoadParams::default(),
            joints: real.joints,
            ..loaded.clone()
        };
        assert_eq!(unloaded, real);
    }

    #[test]
    fn a_world_without_a_load_writes_none_and_a_bad_load_is_refused() {
        let real = World::bundled("real").unwrap();
        assert!(!real.to_json().unwrap().contains("\"load\""));
        let loaded = World::bundled("real-loaded").unwrap();
        assert!(loaded.to_json().unwrap().contains("\"load\""));
        let mut v: serde_json::Value = serde_json::from_str(REAL_JSON).unwrap();
        v["load"] = serde_json::json!({"gravity": 1.5});
        let err = World::from_json(&v.to_string(), Path::new("w.json")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("w.json") && msg.contains("load.gravity"),
            "{msg}"
        );
    }

    #[test]
    fn real_differs_from_sim_where_the_issue_says() {
        let (sim, real) = (
            World::bundled("sim").unwrap(),
            World::bundled("real").unwrap(),
        );
        let arm = Joint::LShoulderPitch;
        assert_eq!(sim.joint(arm).delay_steps, 0);
        assert_eq!(sim.joint(arm).backlash, 0.0);
        assert!(real.joint(arm).delay_steps > 0);
        assert!(real.joint(arm).backlash > 0.0);
        assert!(real.joint(arm).max_rate.is_some());
        assert!(real.gyro.noise_std > 0.0 && sim.gyro.noise_std == 0.0);
        assert_ne!(real.ground.friction, sim.ground.friction);
    }

    #[test]
    fn an_override_changes_only_its_fields() {
        let sim = World::bundled("sim").unwrap();
        let mut v: serde_json::Value = serde_json::from_str(SIM_JSON).unwrap();
        v["joints"] = serde_json::json!({"RKneePitch": {"servo": {"kp": 7.5}, "backlash": 0.01}});
        let w = World::from_json(&v.to_string(), Path::new("w.json")).unwrap();
        let knee = w.joint(Joint::RKneePitch);
        assert_eq!((knee.servo.kp, knee.backlash), (7.5, 0.01));
        assert_eq!(knee.servo.kd, sim.actuator.servo.kd);
        assert_eq!(w.joint(Joint::LKneePitch), &sim.actuator);
    }

    #[test]
    fn a_bad_world_names_the_file_and_the_field() {
        let mut v: serde_json::Value = serde_json::from_str(SIM_JSON).unwrap();
        v["ground"]["friction"] = serde_json::json!(-1.0);
        let e = World::from_json(&v.to_string(), Path::new("bad.json")).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("bad.json") && msg.contains("ground.friction"),
            "{msg}"
        );
        v["ground"]["friction"] = serde_json::json!(0.5);
        v["joints"] = serde_json::json!({"LElbowRoll": {"gain": 1.0}});
        let msg = World::from_json(&v.to_string(), Path::new("bad.json"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("joints.LElbowRoll"), "{msg}");
        v["joints"] = serde_json::json!({"LKneePitch": {"servo": {"stiffnes": 1.0}}});
        let msg = World::from_json(&v.to_string(), Path::new("bad.json"))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("joints.LKneePitch") && msg.contains("stiffnes"),
            "{msg}"
        );
        v["joints"] = serde_json::json!({});
        v["ground"] = serde_json::json!({"friction": 0.5});
        let msg = World::from_json(&v.to_string(), Path::new("bad.json"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("contact_height"), "{msg}");
        let e = World::read(Path::new("/no/such/world.json")).unwrap_err();
        assert!(e.to_string().contains("/no/such/world.json"));
    }

    #[test]
    fn compliance_is_checked_and_off_when_absent() {
        let mut v: serde_json::Value = serde_json::from_str(REAL_JSON).unwrap();
        assert_eq!(
            World::bundled("real").unwrap().compliance.natural_frequency,
            8.0
        );
        v["compliance"] = serde_json::json!({"natural_frequency": -2.0});
        let msg = World::from_json(&v.to_string(), Path::new("bad.json"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("compliance.natural_frequency"), "{msg}");
        // A world file written before the field existed reads as a rigid body.
        v.as_object_mut().unwrap().remove("compliance");
        let old = World::from_json(&v.to_string(), Path::new("old.json")).unwrap();
        assert_eq!(old.compliance.natural_frequency, 0.0);
        assert_eq!(crate::sim::robot::body_params(&old).compliance, 0.0);
    }

    /// Checks `value` against the subset of JSON Schema that `schemas/world.schema.json` uses
    /// (type, properties, required, additionalProperties, minimum/maximum, item counts).
    fn validate(value: &serde_json::Value, schema: &serde_json::Value, at: &str) {
        use serde_json::Value;
        let types: Vec<&str> = match &schema["type"] {
            Value::String(t) => vec![t.as_str()],
            Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
            _ => vec![],
        };
        let kind = match value {
            Value::Null => "null",
            Value::Bool(_) => "boolean",
            Value::Number(n) if n.is_u64() || n.is_i64() => "integer",
            Value::Number(_) => "number",
            Value::String(_) => "string",
            Value::Array(_) => "array",
            Value::Object(_) => "object",
        };
        assert!(
            types.contains(&kind) || (kind == "integer" && types.contains(&"number")),
            "{at}: {kind} is not {types:?}"
        );
        if let (Some(x), Some(lo)) = (value.as_f64(), schema["minimum"].as_f64()) {
            assert!(x >= lo, "{at}: {x} < {lo}");
        }
        if let (Some(x), Some(hi)) = (value.as_f64(), schema["maximum"].as_f64()) {
            assert!(x <= hi, "{at}: {x} > {hi}");
        }
        if let Value::Array(items) = value {
            for (i, item) in items.iter().enumerate() {
                validate(item, &schema["items"], &format!("{at}[{i}]"));
            }
            if let Some(n) = schema["minItems"].as_u64() {
                assert!(items.len() as u64 >= n, "{at}: too few items");
            }
        }
        if let Value::Object(fields) = value {
            let props = schema["properties"].as_object().unwrap();
            for (k, v) in fields {
                let sub = props
                    .get(k)
                    .unwrap_or_else(|| panic!("{at}.{k} is not in the schema"));
                validate(v, sub, &format!("{at}.{k}"));
            }
            for r in schema["required"].as_array().into_iter().flatten() {
                let r = r.as_str().unwrap();
                assert!(fields.contains_key(r), "{at}: required {r} is missing");
            }
        }
    }

    #[test]
    fn bundled_and_written_worlds_follow_the_schema() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas/world.schema.json");
        let schema: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        for text in [SIM_JSON, REAL_JSON, REAL_ARM_JSON] {
            let file: serde_json::Value = serde_json::from_str(text).unwrap();
            validate(&file, &schema, "world");
            let name = file["name"].as_str().unwrap();
            let written: serde_json::Value =
                serde_json::to_value(World::bundled(name).unwrap()).unwrap();
            validate(&written, &schema, name);
        }
        // Every joint can be overridden, and the schema knows every actuator field.
        let joints = schema["properties"]["joints"]["properties"]
            .as_object()
            .unwrap();
        assert_eq!(joints.len(), NUM_JOINTS);
        let actuator = serde_json::to_value(World::bundled("sim").unwrap().actuator).unwrap();
        validate(&actuator, &schema["properties"]["actuator"], "actuator");
    }
}
