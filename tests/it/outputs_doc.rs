//! docs/outputs.md documents every column and field the tool writes: the
//! campaign table's columns, the cycles table's, and the summary's fields.

use tracker::cycles;

fn doc() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/outputs.md")).unwrap()
}

/// Whether the documentation names `name` (as itself or in a
/// `{left,right}` group).
fn named(doc: &str, name: &str) -> bool {
    let grouped = name
        .replace("_left_", "_{left,right}_")
        .replace("_right_", "_{left,right}_");
    doc.contains(&format!("`{name}`")) || doc.contains(&grouped)
}

#[test]
fn every_column_and_field_is_documented() {
    let doc = doc();
    let mut missing = Vec::new();
    for c in tracker::summary::columns() {
        if !named(&doc, c.name) {
            missing.push(format!("campaign column {}", c.name));
        }
    }
    let t: Vec<f64> = (0..300).map(|i| i as f64 / 30.0).collect();
    let alpha = vec![0.0; 300];
    let c = cycles::analyse_standard(&t, &alpha, 0.0);
    for name in c.table().get_column_names() {
        if !named(&doc, name.as_str()) {
            missing.push(format!("cycles column {name}"));
        }
    }
    let p = tracker::params::RunParams::parse("a15c18t135").unwrap();
    let run = tracker::pipeline::RunSpec {
        name: p.name(),
        design: Some(p),
        trial: 1,
        meta: [("operator".to_string(), "jk".into())].into(),
        video: tracker::io::Opened::file(std::path::Path::new("a15c18t135.mp4")),
        voltage: None,
    };
    let s = tracker::pipeline::summary(
        &run,
        &c,
        300,
        0,
        None,
        "voltage log a15c18t135.csv".into(),
        Default::default(),
    );
    let v = serde_json::to_value(&s).unwrap();
    for key in v.as_object().unwrap().keys() {
        if !named(&doc, key) && !doc.contains(&format!("`{key}.")) {
            missing.push(format!("summary field {key}"));
        }
    }
    for key in v["segmentation"].as_object().unwrap().keys() {
        if !doc.contains(&format!("segmentation.{key}")) {
            missing.push(format!("summary field segmentation.{key}"));
        }
    }
    assert!(missing.is_empty(), "not in docs/outputs.md: {missing:?}");
}

/// Each Parquet table's columns are described in docs/outputs.md, which
/// `write_table` stores as field metadata (scripts/check-parquet.sh reads
/// it back with pyarrow): the campaign's, the cycles', the predictions'.
#[test]
fn every_table_column_has_a_stored_description() {
    use tracker::io::column_doc;
    let mut missing = Vec::new();
    for c in tracker::summary::columns() {
        if column_doc("campaign", c.name).is_none() {
            missing.push(format!("campaign.{}", c.name));
        }
    }
    for name in [
        "frame",
        "t_s",
        "alpha_deg",
        "x_mm",
        "y_mm",
        "residual_mm",
        "markers_found",
        "ok",
    ] {
        if column_doc("angles", name).is_none() {
            missing.push(format!("angles.{name}"));
        }
    }
    assert!(missing.is_empty(), "undocumented: {missing:?}");
    // A unit per name where a row names several with several units.
    let peak = column_doc("cycles", "t_peak_s").unwrap();
    assert_eq!(peak.unit, "s");
    assert_eq!(column_doc("cycles", "peak_deg").unwrap().unit, "deg");
    // The grouped names expand; an unknown table or column is None.
    assert!(column_doc("campaign", "held_right_deg").is_some());
    assert!(column_doc("cycles", "no_such_column").is_none());
    // The campaign's metadata columns (any name) have the section's
    // fallback.
    assert!(column_doc("campaign", "operator")
        .unwrap()
        .meaning
        .contains("metadata"));
    assert!(column_doc("no_such_table", "run").is_none());
    // The predictions' model parameters fall back to the section's
    // "(every other column)" row.
    assert_eq!(column_doc("predictions", "kappa").unwrap().unit, "SI");
}
