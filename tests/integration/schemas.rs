//! The documents in `schemas/` say what the code does: the worked example of
//! `schemas/trajectory.md` gives the numbers it states, the machine-readable Arrow schema is
//! the one `ripe generate` writes, and the bundled policy files are valid.

use crate::common;

use std::path::Path;

use arrow_schema::DataType;
use common::Rows;
use ripe::estimate::{EstimateOptions, estimate};
use ripe::io::{ColumnMap, LogSet, Needs};
use ripe::policy::PolicySpec;
use ripe::sim::walk_params::WalkParams;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn worked_example_of_trajectory_md() {
    // The table of schemas/trajectory.md, "Worked example".
    let rows = Rows::from_episodes(&[
        &[(0, 1, 1.0, 0.5, 0.8), (1, 0, 2.0, 0.5, 0.4)],
        &[(0, 0, 0.0, 0.5, 0.2)],
    ]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("example.parquet");
    rows.write(&path, 1024);
    let log = LogSet::open(&[&path], ColumnMap::new(), Needs::default()).unwrap();
    let report = estimate(&log, &EstimateOptions::default()).unwrap();
    let e = &report.estimates;
    assert!((e["is"] - 1.92).abs() < 1e-12, "{e:?}");
    assert!((e["wis"] - 3.84 / 1.68).abs() < 1e-12, "{e:?}");
    assert!((e["pdis"] - 2.08).abs() < 1e-12, "{e:?}");
    assert!((e["pdwis"] - (0.8 + 2.56 / 1.68)).abs() < 1e-12, "{e:?}");
    // The document states 2.2857… and 2.3238… to four places.
    let doc = std::fs::read_to_string(root().join("schemas/trajectory.md")).unwrap();
    assert!(
        doc.contains(&format!("{:.4}", e["wis"])),
        "WIS {} is not in the document",
        e["wis"]
    );
    assert!(
        doc.contains(&format!("{:.4}", e["pdwis"])),
        "PDWIS {} is not in the document",
        e["pdwis"]
    );
}

/// The Arrow type named by one field of Arrow's JSON schema representation.
fn json_type(t: &serde_json::Value) -> DataType {
    match t["name"].as_str().unwrap() {
        "int" => match t["bitWidth"].as_u64().unwrap() {
            64 => DataType::Int64,
            32 => DataType::Int32,
            w => panic!("unexpected width {w}"),
        },
        "floatingpoint" => match t["precision"].as_str().unwrap() {
            "DOUBLE" => DataType::Float64,
            p => panic!("unexpected precision {p}"),
        },
        "bool" => DataType::Boolean,
        other => panic!("unexpected type {other}"),
    }
}

#[test]
fn arrow_schema_document_matches_generated_logs() {
    let text = std::fs::read_to_string(root().join("schemas/trajectory.arrow.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let documented: Vec<(String, DataType, bool)> = doc["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f["name"].as_str().unwrap().to_string(),
                json_type(&f["type"]),
                f["nullable"].as_bool().unwrap(),
            )
        })
        .collect();
    let log = LogSet::open(
        &[root().join("sample_data/gridworld.parquet")],
        ColumnMap::new(),
        Needs::all(),
    )
    .unwrap();
    let written: Vec<(String, DataType, bool)> = log.files[0]
        .arrow_schema
        .fields()
        .iter()
        .map(|f| (f.name().clone(), f.data_type().clone(), f.is_nullable()))
        .collect();
    assert_eq!(documented, written);
}

#[test]
fn bundled_policy_files_are_valid_and_of_documented_kinds() {
    let schema: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("schemas/policy.schema.json")).unwrap(),
    )
    .unwrap();
    let kinds: Vec<&str> = schema["oneOf"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["properties"]["kind"]["const"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds,
        [
            "tabular",
            "softmax",
            "linear_softmax",
            "gaussian_linear",
            "gaussian_mlp",
            "softmax_mlp",
            "gaussian_controller",
            "linear_walk",
            "walk_engine"
        ]
    );
    // Every policy file shipped in sample_data/ and sample_data/policies/ loads and is of a
    // documented kind; the grid world's are 16-state tables.
    let walk_schema: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("schemas/walk_engine.schema.json")).unwrap(),
    )
    .unwrap();
    let walk_kind = &walk_schema["properties"]["kind"]["const"];
    assert_eq!(walk_kind, "walk_engine");
    let (mut seen, mut walk_files) = (0, 0);
    for folder in ["sample_data", "sample_data/policies"] {
        for entry in std::fs::read_dir(root().join(folder)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|x| x == "json") {
                let text = std::fs::read_to_string(&path).unwrap();
                let file: serde_json::Value = serde_json::from_str(&text).unwrap();
                if &file["kind"] == walk_kind {
                    // The walk engine's parameters θ (schemas/walk_engine.schema.json).
                    WalkParams::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                    walk_files += 1;
                    continue;
                }
                let spec = PolicySpec::read(&path).unwrap();
                assert!(kinds.contains(&spec.kind()), "{}", path.display());
                spec.to_policy()
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                if path
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("gridworld."))
                {
                    assert_eq!(
                        PolicySpec::load(&path).unwrap().1.num_states(),
                        16,
                        "{}",
                        path.display()
                    );
                }
                seen += 1;
            }
        }
    }
    // Two grid-world logs and ten more domains' logs, two policies each; 24 library files.
    assert_eq!(seen, 2 * 12 + 24);
    // π0 of the NAO walk engine (Table 7.1).
    assert_eq!(walk_files, 1);
}
