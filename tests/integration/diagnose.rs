//! `ripe diagnose` (issue 9) on data in which the effect is hidden: a seed draws the effect's
//! kind, joint and magnitude, the effect goes into the `sim` world to make a "real" one,
//! measured episodes come from it (with encoder noise), and the diagnosis — which never sees
//! the hidden world — must name the effect and joint, recover its parameters, and shrink the
//! held-out one-step and open-loop errors by at least 80%.

use crate::common;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ripe::diagnose::cartpole::{self, CartPoleModel, CartPoleReplay};
use ripe::diagnose::nao::{Excitation, JointEpisode, NaoJoints, excite};
use ripe::diagnose::{DiagnoseOptions, Diagnosis, diagnose};
use ripe::sim::Joint;
use ripe::sim::actuator::ActuatorParams;
use ripe::sim::nao_arm::ARM_JOINTS;
use ripe::sim::world::World;

/// The encoders' noise in every test (rad): about a tenth of the NAO's 0.1° resolution.
const NOISE: f64 = 2e-4;

fn plan() -> Excitation {
    Excitation {
        episodes: 12,
        steps: 200,
        noise: NOISE,
        ..Excitation::default()
    }
}

/// A hidden effect: its name in the library, the parameters it sets, the values it sets them
/// to, and the relative tolerance on their recovery.
struct Hidden {
    effect: &'static str,
    names: Vec<&'static str>,
    values: Vec<f64>,
    tolerance: f64,
}

/// The effect of library kind `k` at a magnitude drawn from `rng`.
fn draw(k: usize, rng: &mut ChaCha8Rng) -> Hidden {
    let mut u = |lo: f64, hi: f64| rng.random_range(lo..hi);
    let (effect, names, values, tolerance) = match k {
        0 => (
            "command delay",
            vec!["delay_steps"],
            vec![u(1.0, 6.99).floor()],
            0.0,
        ),
        1 => ("gain error", vec!["gain"], vec![u(0.8, 0.92)], 0.02),
        2 => ("offset error", vec!["offset"], vec![u(0.03, 0.08)], 0.05),
        3 => ("rate limit", vec!["max_rate"], vec![u(1.0, 3.0)], 0.05),
        4 => ("PD-gain change", vec!["servo.kp"], vec![u(5.0, 20.0)], 0.1),
        5 => (
            "torque limit",
            vec!["servo.max_torque"],
            vec![u(2.0, 6.0)],
            0.05,
        ),
        6 => (
            "Coulomb friction",
            vec!["servo.coulomb"],
            vec![u(0.2, 0.4)],
            0.1,
        ),
        7 => (
            "viscous friction",
            vec!["servo.viscous"],
            vec![u(0.3, 1.0)],
            0.05,
        ),
        8 => ("backlash", vec!["backlash"], vec![u(0.02, 0.05)], 0.05),
        9 => (
            "heating gain drift",
            vec!["heat_drift", "heat_time_constant"],
            vec![u(0.6, 0.9), u(2.0, 4.0)],
            0.25,
        ),
        _ => (
            "first-order lag",
            vec!["lag_time_constant"],
            vec![u(0.02, 0.08)],
            0.05,
        ),
    };
    Hidden {
        effect,
        names,
        values,
        tolerance,
    }
}

fn set(p: &mut ActuatorParams, name: &str, v: f64) {
    match name {
        "delay_steps" => p.delay_steps = v as usize,
        "gain" => p.gain = v,
        "offset" => p.offset = v,
        "lag_time_constant" => p.lag_time_constant = v,
        "max_rate" => p.max_rate = Some(v),
        "servo.kp" => p.servo.kp = v,
        "servo.max_torque" => p.servo.max_torque = v,
        "servo.coulomb" => p.servo.coulomb = v,
        "servo.viscous" => p.servo.viscous = v,
        "backlash" => p.backlash = v,
        "heat_drift" => p.heat_drift = v,
        "heat_time_constant" => p.heat_time_constant = v,
        other => panic!("no parameter {other}"),
    }
}

fn hide(world: &World, joint: Joint, h: &Hidden) -> World {
    let mut w = world.clone();
    for (name, &v) in h.names.iter().zip(&h.values) {
        set(&mut w.joints[joint.index()], name, v);
    }
    w.name = "hidden".into();
    w
}

fn arm(real: &World, plan: &Excitation, seed: u64) -> Diagnosis<World> {
    measure(real, &ARM_JOINTS, plan, seed)
}

/// Diagnoses `sim` from step responses of `joints` measured in `real`.
fn measure(real: &World, joints: &[Joint], plan: &Excitation, seed: u64) -> Diagnosis<World> {
    let episodes = excite(real, joints, plan, seed);
    let sim = World::bundled("sim").unwrap();
    diagnose(
        &NaoJoints::new(joints.to_vec()),
        &sim,
        &episodes,
        &DiagnoseOptions::default(),
    )
    .unwrap()
}

fn assert_shrinks<M>(d: &Diagnosis<M>, share: f64, what: &str) {
    let (b, a) = (&d.held_out_before, &d.held_out_after);
    common::assert_errors_shrink(b, a, share, what);
    assert!(a.distribution_distance < b.distribution_distance, "{what}");
}

#[test]
fn every_hidden_actuator_effect_is_named_on_its_joint_with_its_parameters() {
    let sim = World::bundled("sim").unwrap();
    for k in 0..11 {
        for draw_seed in [11u64, 12] {
            let mut rng = ChaCha8Rng::seed_from_u64(100 * k as u64 + draw_seed);
            let h = draw(k, &mut rng);
            let joint = ARM_JOINTS[rng.random_range(0..2)];
            let mut plan = plan();
            if h.effect == "heating gain drift" {
                // Heat builds up under load: long episodes of quick steps.
                plan.steps = 600;
                plan.max_hold = 10;
            }
            let d = arm(&hide(&sim, joint, &h), &plan, draw_seed);
            let what = format!("{} on {} at {:?}", h.effect, joint.name(), h.values);
            assert_eq!(d.findings.len(), 1, "{what}: {:#?}", d.findings);
            let f = &d.findings[0];
            assert_eq!(f.candidate.effect, h.effect, "{what}");
            assert_eq!(f.candidate.site, joint.name(), "{what}");
            assert!(f.evidence.delta_bic > 10.0, "{what}");
            for (name, want) in h.names.iter().zip(&h.values) {
                let i = f
                    .candidate
                    .params
                    .iter()
                    .position(|p| p.name == *name)
                    .unwrap();
                let got = f.fit.params[i];
                assert!(
                    (got - want).abs() <= h.tolerance * want.abs(),
                    "{what}: {name} fitted {got}, hidden {want}"
                );
            }
            assert!(d.unexplained.is_empty(), "{what}: {:?}", d.unexplained);
            assert_shrinks(&d, 0.8, &what);
        }
    }
}

#[test]
fn a_clean_log_names_nothing() {
    let sim = World::bundled("sim").unwrap();
    for seed in [1, 2, 3] {
        let d = arm(&sim, &plan(), seed);
        assert!(d.findings.is_empty(), "seed {seed}: {:?}", d.findings);
        assert!(d.unexplained.is_empty(), "seed {seed}: {:?}", d.unexplained);
        let best = &d.rounds[0].scores[0];
        assert!(best.evidence.delta_bic < 10.0, "seed {seed}");
    }
}

#[test]
fn two_simultaneous_effects_are_both_named() {
    let sim = World::bundled("sim").unwrap();
    // On two joints: a delay on the left, backlash on the right.
    let mut real = sim.clone();
    real.joints[Joint::LShoulderPitch.index()].delay_steps = 4;
    real.joints[Joint::RShoulderPitch.index()].backlash = 0.04;
    let d = arm(&real, &plan(), 5);
    let mut named: Vec<String> = d.findings.iter().map(|f| f.candidate.label()).collect();
    named.sort();
    assert_eq!(
        named,
        [
            "backlash on RShoulderPitch",
            "command delay on LShoulderPitch"
        ]
    );
    assert_shrinks(&d, 0.8, "two joints");
    // On one joint: a delay and a gain error.
    let mut real = sim.clone();
    let p = &mut real.joints[Joint::RShoulderPitch.index()];
    p.delay_steps = 2;
    p.gain = 0.9;
    let d = arm(&real, &plan(), 6);
    let mut named: Vec<String> = d.findings.iter().map(|f| f.candidate.label()).collect();
    named.sort();
    assert_eq!(
        named,
        [
            "command delay on RShoulderPitch",
            "gain error on RShoulderPitch"
        ]
    );
    let gain = d
        .findings
        .iter()
        .find(|f| f.candidate.effect == "gain error")
        .unwrap();
    assert!((gain.fit.params[0] - 0.9).abs() < 0.01, "{:?}", gain.fit);
    assert_shrinks(&d, 0.8, "one joint");
}

#[test]
fn an_effect_outside_the_library_is_reported_unexplained_not_misnamed() {
    // The right encoder's mount sways: its reading carries 0.01·sin(2π·t/150 cycles), whatever
    // the joint does. No actuator effect makes a joint read that way.
    let sim = World::bundled("sim").unwrap();
    let mut episodes: Vec<JointEpisode> = excite(&sim, &ARM_JOINTS, &plan(), 8);
    for e in &mut episodes {
        for t in 0..e.angles.steps() {
            let i = t * 2 + 1;
            e.angles.values[i] += 0.01 * (std::f64::consts::TAU * t as f64 / 150.0).sin();
        }
    }
    let d = diagnose(
        &NaoJoints::new(ARM_JOINTS.to_vec()),
        &sim,
        &episodes,
        &DiagnoseOptions::default(),
    )
    .unwrap();
    assert!(d.findings.is_empty(), "{:#?}", d.findings);
    let names: Vec<&str> = d
        .unexplained
        .iter()
        .map(|u| u.residuals.variable.as_str())
        .collect();
    assert_eq!(names, ["RShoulderPitch"]);
}

/// Whether `effect` is among the ways `real`'s actuator differs from `sim`'s.
fn differs(effect: &str, real: &ActuatorParams, sim: &ActuatorParams) -> bool {
    let (r, s) = (&real.servo, &sim.servo);
    match effect {
        "command delay" => real.delay_steps != sim.delay_steps,
        "gain error" => real.gain != sim.gain,
        "offset error" => real.offset != sim.offset,
        "rate limit" => real.max_rate != sim.max_rate,
        "PD-gain change" => r.kp != s.kp || r.kd != s.kd,
        "torque limit" => r.max_torque * r.stiffness != s.max_torque * s.stiffness,
        "Coulomb friction" => r.coulomb != s.coulomb,
        "viscous friction" => r.viscous != s.viscous,
        "backlash" => real.backlash != sim.backlash,
        "heating gain drift" => real.heat_drift != sim.heat_drift,
        other => panic!("unknown effect {other}"),
    }
}

/// Asserts that every finding of `d` on `joints` is a way `real`'s file differs from `sim`'s,
/// and that the effects acting through the joint's kinematics come out at the file's values:
/// the rate limit, the delay, the gain, the backlash and the offset (k_p comes out scaled by
/// the sim's inertia over the real one, which a joint replay cannot tell apart from it).
fn assert_findings_are_the_files(
    d: &Diagnosis<World>,
    sim: &World,
    real: &World,
    joints: &[Joint],
) {
    assert!(!d.findings.is_empty());
    for f in &d.findings {
        let j = Joint::from_name(&f.candidate.site).unwrap();
        assert!(
            differs(&f.candidate.effect, real.joint(j), sim.joint(j)),
            "{} is not in the real world file",
            f.candidate.label()
        );
    }
    let fitted = |effect: &str, joint: Joint| -> f64 {
        let label = format!("{effect} on {}", joint.name());
        d.findings
            .iter()
            .find(|f| f.candidate.label() == label)
            .unwrap_or_else(|| panic!("{label} not named: {:#?}", d.findings))
            .fit
            .params[0]
    };
    for &joint in joints {
        let want = real.joint(joint);
        assert_eq!(fitted("command delay", joint), want.delay_steps as f64);
        let rate = want.max_rate.unwrap();
        assert!((fitted("rate limit", joint) - rate).abs() < 0.02 * rate);
        assert!((fitted("gain error", joint) - want.gain).abs() < 0.01 * want.gain);
        let backlash = fitted("backlash", joint);
        assert!(
            (backlash - want.backlash).abs() < 0.1 * want.backlash,
            "{backlash}"
        );
        if want.offset != 0.0 {
            let offset = fitted("offset error", joint);
            assert!(
                (offset - want.offset).abs() < 0.05 * want.offset.abs(),
                "{offset}"
            );
        }
        let scale = sim.joint(joint).servo.inertia / want.servo.inertia;
        let kp = fitted("PD-gain change", joint);
        assert!(
            (kp - want.servo.kp * scale).abs() < 0.05 * want.servo.kp * scale,
            "{kp}"
        );
    }
}

#[test]
fn the_bundled_real_worlds_arm_findings_are_what_its_file_contains() {
    let (sim, real) = (
        World::bundled("sim").unwrap(),
        World::bundled("real").unwrap(),
    );
    let d = arm(&real, &plan(), 9);
    // The 2 rad/s rate limit, the 3-cycle delay, the 0.97 gain and the 0.015 rad backlash.
    assert_findings_are_the_files(&d, &sim, &real, &ARM_JOINTS);
    let delay = d
        .findings
        .iter()
        .find(|f| f.candidate.effect == "command delay")
        .unwrap();
    let sentence = ripe::diagnose::report::sentence(delay);
    assert!(
        sentence.contains("control cycles = 30.00 ± 5.000 ms"),
        "{sentence}"
    );
    // What is left is the encoders' noise.
    assert!(
        d.held_out_after.open_loop_rms < 2.0 * NOISE,
        "{:?}",
        d.held_out_after
    );
    assert!(d.unexplained.is_empty(), "{:?}", d.unexplained);
    assert_shrinks(&d, 0.8, "real");
}

#[test]
fn the_bundled_real_worlds_leg_findings_from_a_harness_log_are_what_its_file_contains() {
    // The legs stepped with the robot in a harness: a hip, a knee and an ankle, whose file
    // sets a 2-cycle delay, a 5 rad/s rate limit, gain 0.97 and a softer servo on every joint,
    // backlash 0.015 rad (0.03 and an offset of −0.01 rad on the right ankle).
    let (sim, real) = (
        World::bundled("sim").unwrap(),
        World::bundled("real").unwrap(),
    );
    let joints = [Joint::LHipRoll, Joint::RKneePitch, Joint::RAnklePitch];
    let d = measure(&real, &joints, &plan(), 9);
    assert_findings_are_the_files(&d, &sim, &real, &joints);
    // The right ankle's offset and gain error each explain too little of what is left alone:
    // they are named as a pair.
    let offset = d
        .findings
        .iter()
        .find(|f| f.candidate.label() == "offset error on RAnklePitch")
        .unwrap();
    assert_eq!(
        offset.together.as_deref(),
        Some("gain error on RAnklePitch")
    );
    // The ankle keeps a residual of about twice the encoders' noise level (see the README).
    assert!(
        d.held_out_after.open_loop_rms < 0.01 * d.held_out_before.open_loop_rms,
        "{:?} -> {:?}",
        d.held_out_before,
        d.held_out_after
    );
    assert_shrinks(&d, 0.8, "real legs");
}

#[test]
fn cartpole_friction_and_a_weaker_motor_are_named() {
    let gym = CartPoleModel::default();
    let cases = [
        (
            "cart friction",
            CartPoleModel {
                cart_friction: 1.5,
                ..gym
            },
            1.5,
        ),
        ("motor force", CartPoleModel { force: 7.0, ..gym }, 7.0),
        (
            "pole friction",
            CartPoleModel {
                pole_friction: 0.8,
                ..gym
            },
            0.8,
        ),
    ];
    for (effect, real, want) in cases {
        let episodes = cartpole::excite(&real, 16, 40, 1e-4, 3);
        let d = diagnose(
            &CartPoleReplay,
            &gym,
            &episodes,
            &DiagnoseOptions::default(),
        )
        .unwrap();
        assert_eq!(d.findings.len(), 1, "{effect}: {:#?}", d.findings);
        assert_eq!(d.findings[0].candidate.effect, effect);
        let got = d.findings[0].fit.params[0];
        assert!((got - want).abs() < 0.05 * want, "{effect}: {got}");
        assert_shrinks(&d, 0.8, effect);
    }
    let clean = cartpole::excite(&gym, 16, 40, 1e-4, 4);
    let d = diagnose(&CartPoleReplay, &gym, &clean, &DiagnoseOptions::default()).unwrap();
    assert!(d.findings.is_empty(), "{:#?}", d.findings);
}

#[test]
fn the_diagnosis_is_the_same_whatever_the_thread_count() {
    let sim = World::bundled("sim").unwrap();
    let mut real = sim.clone();
    real.joints[Joint::LShoulderPitch.index()].backlash = 0.03;
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| serde_json::to_string(&arm(&real, &plan(), 10)).unwrap())
    };
    assert_eq!(run(1), run(3));
}

/// `ripe generate TARGET --world real --episodes 8 --seed SEED EXTRA…` into a fresh folder
/// `name`, then `ripe diagnose` of it against `sim`: the report folder and diagnose's output.
fn generate_and_diagnose(
    name: &str,
    target: &str,
    seed: &str,
    extra: &[&str],
) -> (tempfile::TempDir, std::path::PathBuf, std::process::Output) {
    let dir = common::temp_dir(name);
    let log = dir.path().join("real.parquet");
    let out = common::ripe()
        .args(["generate", target, "--world", "real", "--episodes", "8"])
        .args(["--seed", seed])
        .args(extra)
        .arg("--output")
        .arg(&log)
        .output()
        .unwrap();
    common::assert_success(&out);
    let report = dir.path().join("report");
    let out = common::ripe()
        .args(["diagnose", "--sim", "sim", "--real"])
        .arg(&log)
        .arg("--out")
        .arg(&report)
        .output()
        .unwrap();
    common::assert_success(&out);
    (dir, report, out)
}

#[test]
fn ripe_diagnose_reads_walk_logs_and_writes_the_report_and_corrected_world() {
    // π_0 walks the whole 30 s in `real`: 3 s of each episode keep the test short.
    let (_dir, report, out) =
        generate_and_diagnose("diagnose_walk", "nao-walk", "2", &["--time-limit", "3"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("ΔBIC") && stdout.contains("held out (2 episodes)"),
        "{stdout}"
    );
    // The log's own walk engine, run again in sim and in the corrected world.
    assert!(
        stdout.contains("Closed loop: the log's walk engine, run again on its 8 episodes"),
        "{stdout}"
    );
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(md.contains("Closed loop:") && md.contains("walk velocity (m/s) gap"));
    for f in [
        "report.md",
        "report.html",
        "findings.json",
        "residuals.svg",
        "trace.svg",
    ] {
        assert!(report.join(f).is_file(), "{f} missing");
    }
    let corrected = World::read(&report.join("world.json")).unwrap();
    assert_eq!(corrected.name, "sim-diagnosed");
    assert_ne!(corrected, World::bundled("sim").unwrap());
    let html = std::fs::read_to_string(report.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("Findings"));
    let findings: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("findings.json")).unwrap())
            .unwrap();
    assert!(!findings["findings"].as_array().unwrap().is_empty());
}

#[test]
fn ripe_diagnose_finds_the_real_arms_delay_in_a_generated_step_log() {
    let (_dir, report, _) = generate_and_diagnose("diagnose_arm_steps", "nao-arm-steps", "3", &[]);
    let dir = report.parent().unwrap().to_path_buf();
    let findings: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("findings.json")).unwrap())
            .unwrap();
    let found = |label: &str| -> f64 {
        findings["findings"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| {
                format!(
                    "{} on {}",
                    f["candidate"]["effect"].as_str().unwrap(),
                    f["candidate"]["site"].as_str().unwrap()
                ) == label
            })
            .unwrap_or_else(|| panic!("{label} not named"))["fit"]["params"][0]
            .as_f64()
            .unwrap()
    };
    for joint in ARM_JOINTS {
        assert_eq!(found(&format!("command delay on {}", joint.name())), 3.0);
        let rate = found(&format!("rate limit on {}", joint.name()));
        assert!((rate - 2.0).abs() < 0.05, "{rate}");
    }
    let bad = common::ripe()
        .args(["generate", "nao-arm-steps", "--noise=-1", "--output"])
        .arg(dir.join("bad.parquet"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(!dir.join("bad.parquet").exists());
}

#[test]
fn ripe_diagnose_reads_a_harness_log_of_the_joints_generate_stepped() {
    let (_dir, report, out) = generate_and_diagnose(
        "diagnose_joint_steps",
        "nao-joint-steps",
        "4",
        &["--joints", "LKneePitch", "--time-limit", "1.5"],
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("LKneePitch: command delay — delay_steps = 2.000"),
        "{text}"
    );
    let world = World::read(&report.join("world.json")).unwrap();
    let knee = world.joint(Joint::LKneePitch);
    assert_eq!(knee.delay_steps, 2);
    assert!((knee.max_rate.unwrap() - 5.0).abs() < 0.1, "{knee:?}");
    let dir = report.parent().unwrap();
    for bad in [
        &["--joints", "LKneePitch,Elbow"][..],
        &["--time-limit", "0.01"],
    ] {
        let out = common::ripe()
            .args(["generate", "nao-joint-steps"])
            .args(bad)
            .arg("--output")
            .arg(dir.join("bad.parquet"))
            .output()
            .unwrap();
        assert!(!out.status.success(), "{bad:?}");
        assert!(!dir.join("bad.parquet").exists());
    }
}

#[test]
fn ripe_diagnose_rejects_a_log_it_cannot_replay() {
    let tmp = common::temp_dir("diagnose_bad");
    let dir = tmp.path();
    let out = common::ripe()
        .args([
            "diagnose",
            "--sim",
            "sim",
            "--real",
            "sample_data/gridworld.parquet",
            "--out",
        ])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_ne!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nao-arm") && err.contains("gridworld"),
        "{err}"
    );
    assert!(
        !dir.join("out").exists(),
        "nothing is written for a log it cannot read"
    );
}

#[test]
fn the_diagnose_arm_experiment_compares_transfer_from_both_simulators() {
    let tmp = common::temp_dir("diagnose_arm");
    let dir = tmp.path();
    let out = common::ripe()
        .args([
            "experiment",
            "diagnose-arm",
            "--trials",
            "3",
            "--iterations",
            "60",
        ])
        .args(["--sizes", "8", "--out"])
        .arg(dir)
        .output()
        .unwrap();
    common::assert_success(&out);
    for f in [
        "transfer.csv",
        "corrected_world.json",
        "diagnosis_report.md",
        "summary.md",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    // simulator, trial, predicted return, real return, distance.
    let csv = std::fs::read_to_string(dir.join("transfer.csv")).unwrap();
    let rows = |simulator: &str| -> Vec<(f64, f64)> {
        csv.lines()
            .filter_map(|l| l.strip_prefix(&format!("{simulator},")))
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                (v[1], v[2])
            })
            .collect()
    };
    let (original, corrected) = (rows("original sim"), rows("corrected sim"));
    assert_eq!((original.len(), corrected.len()), (3, 3), "{csv}");
    assert_eq!(rows("real itself (reference)").len(), 3, "{csv}");
    let mean = |r: &[(f64, f64)], f: fn(&(f64, f64)) -> f64| -> f64 {
        r.iter().map(f).sum::<f64>() / r.len() as f64
    };
    // The policies learned in the corrected simulator do better in real, and their value
    // there predicts their value in real; the original simulator's overpromise.
    let real_return = |r: &(f64, f64)| r.1;
    let gap = |r: &(f64, f64)| (r.0 - r.1).abs() / r.0;
    assert!(
        mean(&corrected, real_return) > 2.0 * mean(&original, real_return),
        "{csv}"
    );
    assert!(mean(&corrected, gap) < 0.25, "{csv}");
    assert!(mean(&original, gap) > 0.5, "{csv}");
    let corrected = World::read(&dir.join("corrected_world.json")).unwrap();
    let sim = World::bundled("sim").unwrap();
    assert_ne!(
        corrected.joints, sim.joints,
        "the diagnosis changed the shoulders"
    );
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("rate limit"), "{summary}");
}
