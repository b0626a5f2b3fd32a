//! `ripe diagnose` of walk logs (issue 9): the world-level effects — gyroscope bias and noise,
//! ground friction, the torso's mass placement — hidden in the `sim` world, π_0's walk logged
//! in it, and the diagnosis, which never sees the hidden world, must name the effect on the
//! body, recover its parameters and shrink the held-out errors and the walk-velocity gap.

use crate::common;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ripe::diagnose::nao::read_log;
use ripe::diagnose::{DiagnoseOptions, Diagnosis, diagnose};
use ripe::io::write::WriteOptions;
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::sim::nao_walk_engine::SIM_TIME_LIMIT;
use ripe::sim::walk_params::WalkParams;
use ripe::sim::walk_rollouts::{LoggedWalk, generate_walk_log};
use ripe::sim::world::World;

/// π_0's walk in `real`, 8 episodes from `seed` of at most `time_limit` seconds, logged and
/// diagnosed against `sim`, and the log's walk as its metadata records it.
fn walk_log(
    real: &World,
    seed: u64,
    time_limit: f64,
    name: &str,
) -> (Diagnosis<World>, LoggedWalk) {
    let tmp = common::temp_dir(name);
    let dir = tmp.path();
    let path = dir.join("walk.parquet");
    generate_walk_log(
        real,
        &WalkParams::default(),
        8,
        seed,
        time_limit,
        &WriteOptions::default(),
        &path,
    )
    .unwrap();
    let needs = Needs {
        state: true,
        action: true,
        terminal: true,
        ..Needs::default()
    };
    let log = LogSet::open(&[&path], ColumnMap::new(), needs).unwrap();
    let (sim, episodes) = read_log(&log).unwrap();
    let d = diagnose(
        &sim,
        &World::bundled("sim").unwrap(),
        &episodes,
        &DiagnoseOptions::default(),
    )
    .unwrap();
    (d, LoggedWalk::from_metadata(&log.metadata.all).unwrap())
}

/// [`walk_log`]'s diagnosis of `sim` with an effect hidden in it, in SimSpark's episodes of
/// at most 7.5 s.
fn walk(real: &World, seed: u64, name: &str) -> Diagnosis<World> {
    walk_log(real, seed, SIM_TIME_LIMIT, name).0
}

/// The one finding, which must be `effect` with parameters within `tolerance` (absolute) of
/// `want`.
fn assert_named(d: &Diagnosis<World>, effect: &str, want: &[f64], tolerance: &[f64]) {
    let found: Vec<String> = d.findings.iter().map(|f| f.candidate.label()).collect();
    let f = d
        .findings
        .iter()
        .find(|f| f.candidate.effect == effect)
        .unwrap_or_else(|| panic!("{effect} not named; found {found:?}"));
    for ((got, want), tol) in f.fit.params.iter().zip(want).zip(tolerance) {
        assert!(
            (got - want).abs() <= *tol,
            "{effect}: {:?} for {want:?}",
            f.fit.params
        );
    }
}

/// The held-out errors and the velocity gap shrink by at least `share`.
fn assert_shrinks(d: &Diagnosis<World>, share: f64, what: &str) {
    let (b, a) = (&d.held_out_before, &d.held_out_after);
    common::assert_errors_shrink(b, a, share, what);
    let (gb, ga) = (b.value_gap.unwrap(), a.value_gap.unwrap());
    assert!(
        ga.abs() <= (1.0 - share) * gb.abs(),
        "{what}: gap {gb} -> {ga}"
    );
}

#[test]
fn a_hidden_gyroscope_bias_is_named_with_its_two_axes() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for trial in 0..2u64 {
        let sign = |rng: &mut ChaCha8Rng| if rng.random::<bool>() { 1.0 } else { -1.0 };
        let bias = [
            sign(&mut rng) * rng.random_range(0.005..0.05),
            sign(&mut rng) * rng.random_range(0.005..0.05),
        ];
        let mut real = World::bundled("sim").unwrap();
        real.gyro.bias = bias;
        let d = walk(&real, trial, &format!("body_bias_{trial}"));
        assert_eq!(d.findings.len(), 1, "{:?}", d.findings);
        assert_named(&d, "gyroscope bias", &bias, &[1e-4, 1e-4]);
        assert_eq!(d.findings[0].candidate.site, "gyroscope");
        // A bias moves the gyroscope, not the walk: nothing to shrink in the velocity.
        let (b, a) = (&d.held_out_before, &d.held_out_after);
        assert!(a.open_loop_rms <= 0.2 * b.open_loop_rms, "{b:?} -> {a:?}");
    }
}

#[test]
fn a_hidden_ground_friction_is_named_and_the_velocity_gap_closes() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    for trial in 0..3u64 {
        let mu = rng.random_range(0.65..0.9);
        let mut real = World::bundled("sim").unwrap();
        real.ground.friction = mu;
        let (d, logged) = walk_log(
            &real,
            10 + trial,
            SIM_TIME_LIMIT,
            &format!("body_friction_{trial}"),
        );
        assert_eq!(d.findings.len(), 1, "μ = {mu}: {:?}", d.findings);
        assert_named(&d, "ground friction", &[mu], &[0.02 * mu]);
        // The foot slides where sim's grip held: the logged walk is slower than sim says.
        assert!(d.held_out_before.value_gap.unwrap() < 0.0, "μ = {mu}");
        assert_shrinks(&d, 0.8, &format!("μ = {mu}"));
        // Closed loop too: the log's walk engine in the corrected world walks as logged.
        let sim = World::bundled("sim").unwrap();
        let before = logged.velocity - logged.velocity_in(&sim);
        let after = logged.velocity - logged.velocity_in(&d.model);
        assert!(
            before < 0.0 && after.abs() <= 0.2 * before.abs(),
            "{before} -> {after}"
        );
    }
}

#[test]
fn a_hidden_torso_mass_placement_is_named() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for trial in 0..2u64 {
        let (com_x, payload) = (rng.random_range(-0.012..0.012), rng.random_range(0.1..0.4));
        let mut real = World::bundled("sim").unwrap();
        real.torso.com_x = com_x;
        real.torso.payload = payload;
        let d = walk(&real, 20 + trial, &format!("body_torso_{trial}"));
        assert_eq!(d.findings.len(), 1, "{com_x}, {payload}: {:?}", d.findings);
        assert_named(&d, "torso mass placement", &[com_x, payload], &[1e-3, 0.03]);
        let (b, a) = (&d.held_out_before, &d.held_out_after);
        assert!(a.open_loop_rms <= 0.2 * b.open_loop_rms, "{b:?} -> {a:?}");
    }
}

#[test]
fn gyroscope_noise_is_named_from_the_spread_it_leaves() {
    for (trial, sigma) in [0.01, 0.05].into_iter().enumerate() {
        let mut real = World::bundled("sim").unwrap();
        real.gyro.noise_std = sigma;
        let d = walk(&real, 30 + trial as u64, &format!("body_noise_{trial}"));
        assert_eq!(d.findings.len(), 1, "σ = {sigma}: {:?}", d.findings);
        assert_named(&d, "gyroscope noise", &[sigma], &[0.03 * sigma]);
        assert_eq!(d.model.gyro.noise_std, d.findings[0].fit.params[0]);
        assert!(d.unexplained.is_empty(), "σ = {sigma}: {:?}", d.unexplained);
    }
}

#[test]
fn friction_bias_and_noise_together_are_all_named() {
    let mut real = World::bundled("sim").unwrap();
    real.ground.friction = 0.75;
    real.gyro.bias = [0.02, -0.01];
    real.gyro.noise_std = 0.02;
    let d = walk(&real, 40, "body_three");
    let mut effects: Vec<&str> = d
        .findings
        .iter()
        .map(|f| f.candidate.effect.as_str())
        .collect();
    effects.sort_unstable();
    assert_eq!(
        effects,
        ["ground friction", "gyroscope bias", "gyroscope noise"]
    );
    assert_named(&d, "ground friction", &[0.75], &[0.015]);
    assert_named(&d, "gyroscope bias", &[0.02, -0.01], &[2e-3, 2e-3]);
    assert_named(&d, "gyroscope noise", &[0.02], &[1e-3]);
    let gap = |e: &ripe::diagnose::verify::Errors| e.value_gap.unwrap().abs();
    assert!(gap(&d.held_out_after) <= 0.2 * gap(&d.held_out_before));
}

#[test]
fn a_clean_walk_log_names_nothing() {
    let d = walk(&World::bundled("sim").unwrap(), 50, "body_clean");
    assert!(d.findings.is_empty(), "{:?}", d.findings);
    assert!(d.unexplained.is_empty(), "{:?}", d.unexplained);
    assert!(d.held_out_before.value_gap.unwrap().abs() < 1e-9);
}

#[test]
fn the_bundled_real_worlds_body_findings_are_in_its_file() {
    let (sim, real) = (
        World::bundled("sim").unwrap(),
        World::bundled("real").unwrap(),
    );
    // π_0 walks the whole 30 s in `real`; 3 s of each episode keep the test short.
    let d = walk_log(&real, 2, 3.0, "body_real").0;
    let body: Vec<_> = d
        .findings
        .iter()
        .filter(|f| ["gyroscope", "ground", "torso"].contains(&f.candidate.site.as_str()))
        .collect();
    for f in &body {
        let differs = match f.candidate.effect.as_str() {
            "gyroscope bias" => real.gyro.bias != sim.gyro.bias,
            "gyroscope noise" => real.gyro.noise_std != sim.gyro.noise_std,
            "ground friction" => real.ground.friction != sim.ground.friction,
            "torso mass placement" => real.torso != sim.torso,
            other => panic!("unknown body effect {other}"),
        };
        assert!(
            differs,
            "{} is not in the real world file",
            f.candidate.label()
        );
    }
    // Backward elimination leaves only effects the final model still needs.
    for f in &d.findings {
        assert!(f.evidence.delta_bic > 10.0, "{}", f.candidate.label());
    }
    // The slipperier ground and the torso's mass placement are the body's largest
    // differences for π_0's walk; the walk does not tip over, so both come out as in the file
    // (0.6000, 4.000 mm and 0.1000 kg on this log).
    assert_named(&d, "ground friction", &[real.ground.friction], &[0.005]);
    assert_named(
        &d,
        "torso mass placement",
        &[real.torso.com_x, real.torso.payload],
        &[0.001, 0.01],
    );
    // The gyroscope, checked against the logged rotation, shows its bias and its noise (each
    // within two of its standard errors on these 8 short episodes: 2 and 1.2 mrad/s).
    assert_named(&d, "gyroscope bias", &real.gyro.bias, &[0.004, 0.004]);
    assert_named(&d, "gyroscope noise", &[real.gyro.noise_std], &[0.0025]);
}
