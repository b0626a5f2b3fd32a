//! The 15 parameters of the UNSW walk engine (Table 7.1), their initial values, and the search
//! range and step size CMA-ES uses for each.
//!
//! Section 7.4.1.4 optimises exactly these 15 numbers; the values of the open source release are
//! the initial policy π_0. The dissertation lists names and values only: the units, the ranges
//! and the CMA-ES step sizes here are this implementation's (see each [`ParamSpec`]).

use std::path::Path;

use crate::error::{Error, Location, Result};
use crate::policy::PolicySpec;

/// Number of walk-engine parameters (Table 7.1).
pub const NUM_PARAMS: usize = 15;

/// One row of Table 7.1 with what a search needs to know about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// The parameter's name in Table 7.1.
    pub name: &'static str,
    /// The snake-case key used in files and metadata.
    pub key: &'static str,
    /// Unit of the value in this implementation.
    pub unit: &'static str,
    /// The initial value (Table 7.1).
    pub initial: f64,
    /// Smallest value the engine accepts.
    pub low: f64,
    /// Largest value the engine accepts.
    pub high: f64,
    /// CMA-ES initial step size: about a tenth of the initial value.
    pub sigma: f64,
}

/// Table 7.1 in its order, with units, accepted ranges and CMA-ES step sizes.
///
/// The ranges keep the engine well defined (positive periods and maxima, a hip height the legs
/// can reach: at most 0.245 m of the 0.248 m straight leg) and are wide enough that CMA-ES is not
/// hemmed in around π_0.
pub const TABLE_7_1: [ParamSpec; NUM_PARAMS] = [
    spec(
        "Center of Mass Offset",
        "com_offset",
        "m",
        0.01,
        -0.03,
        0.05,
        0.002,
    ),
    spec(
        "Base Walk Period",
        "base_walk_period",
        "s",
        0.23,
        0.08,
        0.6,
        0.02,
    ),
    spec(
        "Walk Hip Height",
        "walk_hip_height",
        "m",
        0.23,
        0.19,
        0.245,
        0.005,
    ),
    spec("Max Forward", "max_forward", "m/s", 0.3, 0.01, 0.8, 0.03),
    spec("Max Left Step", "max_left", "m/s", 0.2, 0.01, 0.5, 0.02),
    spec("Max Turn", "max_turn", "rad/s", 0.87, 0.01, 2.0, 0.08),
    spec(
        "Max Forward Change",
        "max_forward_change",
        "m/s per step",
        0.15,
        0.005,
        0.8,
        0.015,
    ),
    spec(
        "Max Left Change",
        "max_left_change",
        "m/s per step",
        0.2,
        0.005,
        0.5,
        0.02,
    ),
    spec(
        "Max Turn Change",
        "max_turn_change",
        "rad/s per step",
        0.8,
        0.01,
        2.0,
        0.08,
    ),
    spec(
        "Base Leg Lift",
        "base_leg_lift",
        "m",
        0.012,
        0.0,
        0.05,
        0.002,
    ),
    spec("Arm Swing", "arm_swing", "rad/m", 6.0, 0.0, 20.0, 0.6),
    spec(
        "Pendulum Height",
        "pendulum_height",
        "mm",
        300.0,
        50.0,
        2000.0,
        30.0,
    ),
    spec(
        "Forward Extra Foot Height",
        "forward_extra_foot_height",
        "m",
        0.01,
        0.0,
        0.05,
        0.002,
    ),
    spec(
        "Left Extra Foot Height",
        "left_extra_foot_height",
        "m",
        0.02,
        0.0,
        0.06,
        0.002,
    ),
    spec(
        "Start Lift Divisor",
        "start_lift_divisor",
        "1",
        3.5,
        1.0,
        10.0,
        0.35,
    ),
];

const fn spec(
    name: &'static str,
    key: &'static str,
    unit: &'static str,
    initial: f64,
    low: f64,
    high: f64,
    sigma: f64,
) -> ParamSpec {
    ParamSpec {
        name,
        key,
        unit,
        initial,
        low,
        high,
        sigma,
    }
}

/// The walk engine's parameters θ (Table 7.1); a value that exists is within [`TABLE_7_1`]'s
/// ranges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkParams {
    /// Forward shift of the hips over the feet (m): every foot is placed this far behind its hip.
    pub com_offset: f64,
    /// Duration of one step, one foot's swing (s).
    pub base_walk_period: f64,
    /// Height of the hip joints above the soles while walking (m).
    pub walk_hip_height: f64,
    /// Semi-axis of the command ellipsoid in forward speed (m/s).
    pub max_forward: f64,
    /// Semi-axis of the command ellipsoid in sideways speed (m/s).
    pub max_left: f64,
    /// Semi-axis of the command ellipsoid in turn rate (rad/s).
    pub max_turn: f64,
    /// Largest change of the forward command from one step to the next (m/s).
    pub max_forward_change: f64,
    /// Largest change of the sideways command from one step to the next (m/s).
    pub max_left_change: f64,
    /// Largest change of the turn command from one step to the next (rad/s).
    pub max_turn_change: f64,
    /// Swing-foot lift of a step in place (m).
    pub base_leg_lift: f64,
    /// Shoulder pitch per metre of the opposite foot's forward position (rad/m).
    pub arm_swing: f64,
    /// Height of the linear inverted pendulum that plans the sideways sway (mm).
    pub pendulum_height: f64,
    /// Extra lift at full forward speed (m).
    pub forward_extra_foot_height: f64,
    /// Extra lift at full sideways speed (m).
    pub left_extra_foot_height: f64,
    /// The first step's lift is divided by this.
    pub start_lift_divisor: f64,
}

/// π_0: the initial values of Table 7.1.
pub const INITIAL: WalkParams = {
    let mut v = [0.0; NUM_PARAMS];
    let mut i = 0;
    while i < NUM_PARAMS {
        v[i] = TABLE_7_1[i].initial;
        i += 1;
    }
    WalkParams::from_array(v)
};

impl Default for WalkParams {
    /// π_0: [`INITIAL`].
    fn default() -> Self {
        INITIAL
    }
}

impl WalkParams {
    /// The parameters of vector `theta` in Table 7.1's order.
    ///
    /// # Errors
    /// A usage error when `theta` does not have 15 entries or an entry is not finite or lies
    /// outside its range in [`TABLE_7_1`] (the message names the parameter).
    pub fn from_vector(theta: &[f64]) -> Result<WalkParams> {
        let v: [f64; NUM_PARAMS] = theta.try_into().map_err(|_| {
            Error::usage(format!(
                "a walk-engine parameter vector has {NUM_PARAMS} entries (Table 7.1), got {}",
                theta.len()
            ))
        })?;
        for (x, s) in v.iter().zip(&TABLE_7_1) {
            if !(x.is_finite() && s.low <= *x && *x <= s.high) {
                return Err(Error::usage(format!(
                    "walk-engine parameter {} = {x} is outside [{}, {}] {}",
                    s.key, s.low, s.high, s.unit
                )));
            }
        }
        Ok(WalkParams::from_array(v))
    }

    /// The parameters of `theta` after clamping every entry into its range (what a search
    /// evaluates for a candidate outside the box).
    ///
    /// # Errors
    /// A usage error when `theta` does not have 15 entries or an entry is NaN.
    pub fn clamped(theta: &[f64]) -> Result<WalkParams> {
        let clamped: Vec<f64> = theta
            .iter()
            .zip(&TABLE_7_1)
            .map(|(x, s)| x.clamp(s.low, s.high))
            .collect();
        if theta.len() == NUM_PARAMS {
            WalkParams::from_vector(&clamped)
        } else {
            WalkParams::from_vector(theta)
        }
    }

    /// θ as a vector in Table 7.1's order.
    pub fn to_vector(&self) -> [f64; NUM_PARAMS] {
        [
            self.com_offset,
            self.base_walk_period,
            self.walk_hip_height,
            self.max_forward,
            self.max_left,
            self.max_turn,
            self.max_forward_change,
            self.max_left_change,
            self.max_turn_change,
            self.base_leg_lift,
            self.arm_swing,
            self.pendulum_height,
            self.forward_extra_foot_height,
            self.left_extra_foot_height,
            self.start_lift_divisor,
        ]
    }

    /// The CMA-ES step sizes in Table 7.1's order.
    pub fn sigmas() -> [f64; NUM_PARAMS] {
        TABLE_7_1.map(|s| s.sigma)
    }

    /// The keys in Table 7.1's order, for file and log metadata.
    pub fn keys() -> [&'static str; NUM_PARAMS] {
        TABLE_7_1.map(|s| s.key)
    }

    /// The parameters of a policy file's `theta` and optional `names`.
    ///
    /// # Errors
    /// A description of `names` other than [`WalkParams::keys`] in order, or of θ out of range.
    pub fn from_file(theta: &[f64], names: Option<&[String]>) -> std::result::Result<Self, String> {
        if let Some(names) = names
            && names != WalkParams::keys()
        {
            return Err(format!(
                "names must be the Table 7.1 keys in order, {:?}",
                WalkParams::keys()
            ));
        }
        WalkParams::from_vector(theta).map_err(|e| e.to_string())
    }

    /// Reads a walk-engine policy file (`schemas/walk_engine.schema.json`):
    /// `{"kind": "walk_engine", "theta": [15 numbers], "names": [optional keys]}` and an
    /// optional `log_std` (σ per joint of [`crate::policies::walk_engine`]), not read here.
    ///
    /// # Errors
    /// An I/O error when the file cannot be read; a data error naming the file when it is not
    /// such a file, its `names` are not [`WalkParams::keys`] in order, or θ is out of range.
    pub fn load(path: &Path) -> Result<WalkParams> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let bad = |m: String| Error::data(Location::file(path), m);
        let spec: PolicySpec = serde_json::from_str(&text)
            .map_err(|e| bad(format!("not a walk-engine policy file: {e}")))?;
        let PolicySpec::WalkEngine { theta, names, .. } = spec else {
            return Err(bad(format!(
                "a {} policy, not a walk-engine one (kind walk_engine)",
                spec.kind()
            )));
        };
        WalkParams::from_file(&theta, names.as_deref()).map_err(bad)
    }

    /// Writes θ as a walk-engine policy file, with its names, atomically.
    ///
    /// # Errors
    /// An I/O error when the file cannot be written.
    pub fn save(&self, path: &Path) -> Result<()> {
        let spec = PolicySpec::WalkEngine {
            theta: self.to_vector().to_vec(),
            names: Some(WalkParams::keys().map(String::from).to_vec()),
            log_std: None,
        };
        crate::io::write::write_text_atomic(path, &spec.to_json()?)
    }

    const fn from_array(v: [f64; NUM_PARAMS]) -> WalkParams {
        WalkParams {
            com_offset: v[0],
            base_walk_period: v[1],
            walk_hip_height: v[2],
            max_forward: v[3],
            max_left: v[4],
            max_turn: v[5],
            max_forward_change: v[6],
            max_left_change: v[7],
            max_turn_change: v[8],
            base_leg_lift: v[9],
            arm_swing: v[10],
            pendulum_height: v[11],
            forward_extra_foot_height: v[12],
            left_extra_foot_height: v[13],
            start_lift_divisor: v[14],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_7_1() {
        let p = WalkParams::default();
        assert_eq!(p.com_offset, 0.01);
        assert_eq!(p.base_walk_period, 0.23);
        assert_eq!(p.walk_hip_height, 0.23);
        assert_eq!(p.max_forward, 0.3);
        assert_eq!(p.max_left, 0.2);
        assert_eq!(p.max_turn, 0.87);
        assert_eq!(p.max_forward_change, 0.15);
        assert_eq!(p.max_left_change, 0.2);
        assert_eq!(p.max_turn_change, 0.8);
        assert_eq!(p.base_leg_lift, 0.012);
        assert_eq!(p.arm_swing, 6.0);
        assert_eq!(p.pendulum_height, 300.0);
        assert_eq!(p.forward_extra_foot_height, 0.01);
        assert_eq!(p.left_extra_foot_height, 0.02);
        assert_eq!(p.start_lift_divisor, 3.5);
    }

    #[test]
    fn vector_round_trips_and_every_initial_value_is_inside_its_range() {
        let p = WalkParams::default();
        assert_eq!(WalkParams::from_vector(&p.to_vector()).unwrap(), p);
        for s in &TABLE_7_1 {
            assert!(s.low < s.initial && s.initial < s.high, "{}", s.key);
            assert!(s.sigma > 0.0 && s.sigma < s.high - s.low, "{}", s.key);
        }
        let keys = WalkParams::keys();
        assert_eq!(keys[1], "base_walk_period");
        assert_eq!(keys.len(), NUM_PARAMS);
    }

    #[test]
    fn out_of_range_and_wrong_length_are_usage_errors() {
        let mut v = WalkParams::default().to_vector();
        v[1] = 0.01; // a 10 ms step period is below the 0.08 s floor
        let err = WalkParams::from_vector(&v).unwrap_err();
        assert!(err.is_usage() && err.to_string().contains("base_walk_period"));
        assert!(WalkParams::from_vector(&v[..14]).unwrap_err().is_usage());
        v[1] = f64::NAN;
        assert!(WalkParams::from_vector(&v).is_err());
        assert!(WalkParams::clamped(&v).is_err());
        v[1] = 0.01;
        assert_eq!(WalkParams::clamped(&v).unwrap().base_walk_period, 0.08);
    }

    #[test]
    fn policy_files_round_trip_and_the_bundled_pi0_is_table_7_1() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let pi0 = WalkParams::load(&root.join("sample_data/policies/nao-walk-engine.pi0.json"));
        assert_eq!(pi0.unwrap(), WalkParams::default());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("theta.json");
        let p = WalkParams {
            base_walk_period: 0.2,
            ..WalkParams::default()
        };
        p.save(&path).unwrap();
        assert_eq!(WalkParams::load(&path).unwrap(), p);
        // Reordered names, a foreign kind and a bad value are data errors naming the file.
        let text = std::fs::read_to_string(&path).unwrap();
        for bad in [
            text.replacen("com_offset", "arm_swing", 1),
            text.replace("walk_engine", "softmax"),
            text.replace("0.2,", "-5.0,"),
        ] {
            std::fs::write(&path, bad).unwrap();
            let err = WalkParams::load(&path).unwrap_err();
            assert!(matches!(err, Error::Data { .. }), "{err}");
        }
    }
}
