//! A campaign's designs: each design's trials together, their classes
//! and the mean and spread of their plateaus and held angles
//! (`campaign_designs.*`).

use super::RunSummary;

/// The runs grouped by design (their trials), in the order first seen;
/// runs of unknown design are in no group.
fn by_design(rows: &[RunSummary]) -> Vec<(String, Vec<&RunSummary>)> {
    let mut designs: Vec<(String, Vec<&RunSummary>)> = Vec::new();
    for r in rows {
        let Some(design) = r.params() else { continue };
        let name = design.name();
        match designs.iter_mut().find(|d| d.0 == name) {
            Some(d) => d.1.push(r),
            None => designs.push((name, vec![r])),
        }
    }
    designs
}

/// The mean (or, with `sd`, the standard deviation) of a field over a
/// design's trials, its NaNs left out: none without a value, and no sd
/// under two.
fn mean_or_sd(rs: &[&RunSummary], f: fn(&RunSummary) -> f64, sd: bool) -> Option<f64> {
    let v: Vec<f64> = rs.iter().map(|r| f(r)).filter(|x| x.is_finite()).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    match (sd, v.len()) {
        (_, 0) | (true, 1) => None,
        (false, _) => Some(mean),
        (true, _) => Some((v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()),
    }
}

/// Per design, over its trials: how many, their classes, and the mean and
/// standard deviation (null under two trials) of the plateaus and held
/// angles per side (`campaign_designs.*`).
pub fn designs_table(rows: &[RunSummary]) -> polars::prelude::DataFrame {
    use polars::prelude::*;
    let designs = by_design(rows);
    let stat = |f: fn(&RunSummary) -> f64, sd: bool| -> Vec<Option<f64>> {
        designs
            .iter()
            .map(|(_, rs)| mean_or_sd(rs, f, sd))
            .collect()
    };
    let mut cols: Vec<Column> = vec![
        Column::new(
            "design".into(),
            designs.iter().map(|d| d.0.clone()).collect::<Vec<_>>(),
        ),
        Column::new(
            "a_mm".into(),
            designs.iter().map(|d| d.1[0].a_mm).collect::<Vec<_>>(),
        ),
        Column::new(
            "c_mm".into(),
            designs.iter().map(|d| d.1[0].c_mm).collect::<Vec<_>>(),
        ),
        Column::new(
            "t_mm".into(),
            designs.iter().map(|d| d.1[0].t_mm).collect::<Vec<_>>(),
        ),
        Column::new(
            "trials".into(),
            designs.iter().map(|d| d.1.len() as u32).collect::<Vec<_>>(),
        ),
        Column::new(
            "classes".into(),
            designs
                .iter()
                .map(|d| {
                    let mut c: Vec<&str> = d.1.iter().map(|r| r.class.as_str()).collect();
                    c.sort();
                    c.dedup();
                    c.join("/")
                })
                .collect::<Vec<_>>(),
        ),
    ];
    type Field = fn(&RunSummary) -> f64;
    let fields: [(&str, Field); 4] = [
        ("plateau_left", |r| r.sides.left.plateau_deg),
        ("plateau_right", |r| r.sides.right.plateau_deg),
        ("held_left", |r| r.sides.left.held_deg),
        ("held_right", |r| r.sides.right.held_deg),
    ];
    for (name, f) in fields {
        cols.push(Column::new(
            format!("{name}_mean_deg").into(),
            stat(f, false),
        ));
        cols.push(Column::new(format!("{name}_sd_deg").into(), stat(f, true)));
    }
    cols.push(Column::new(
        "model_plateau_deg".into(),
        stat(|r| r.model_plateau(), false),
    ));
    DataFrame::new(designs.len(), cols).expect("columns of equal length")
}
