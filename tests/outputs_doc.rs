//! docs/outputs.md documents every column and field the tool writes: the
//! campaign table's columns, the cycles table's, and the summary's fields.

use tracker::cycles::{self, Series, Thresholds};
use tracker::protocol::Protocol;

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
    for c in tracker::summary::COLUMNS {
        if !named(&doc, c.name) {
            missing.push(format!("campaign column {}", c.name));
        }
    }
    let t: Vec<f64> = (0..300).map(|i| i as f64 / 30.0).collect();
    let alpha = vec![0.0; 300];
    let c = cycles::analyse(
        &Series {
            t: &t,
            alpha: &alpha,
        },
        &Protocol::default(),
        None,
        &Thresholds::default(),
        0.0,
    );
    for name in c.table().get_column_names() {
        if !named(&doc, name.as_str()) {
            missing.push(format!("cycles column {name}"));
        }
    }
    let p = tracker::params::RunId::parse("a15c18t135").unwrap();
    let s = tracker::pipeline::summary(&p, &c, 300, 0, None, Default::default());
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
