//! `report.html`: one self-contained page (figures inlined) with the
//! campaign table, the figures, each run's angle figure, the compliance
//! runs, and what failed or was flagged, each section built apart.

use crate::compliance::ComplianceRun;
use crate::error::Result;
use crate::io::Provenance;
use crate::summary::{columns, RunSummary};
use std::path::Path;

const HEAD: &str = "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>tracker campaign report</title>\
     <style>body{font-family:sans-serif;margin:2em;max-width:1400px}\
     .wide{overflow-x:auto}table{border-collapse:collapse;font-size:0.9em}\
     td,th{border:1px solid #bbb;padding:2px 6px;text-align:right;white-space:nowrap;vertical-align:top}\
     td.text{text-align:left;white-space:normal;min-width:28em}th{background:#f2f2f2}\
     img{max-width:100%}figure{margin:1.5em 0}figcaption{max-width:60em}</style></head><body><h1>Campaign report</h1>";

/// The run folders a merge left out: failed (run, why), stale, and
/// copies of another (copy, kept).
pub struct LeftOut<'a> {
    pub failed: &'a [(String, String)],
    pub stale: &'a [String],
    pub duplicates: &'a [(String, String)],
}

/// Writes `<dir>/report.html` from the merged runs, the campaign figures
/// in `dir` and the runs' figures in their folders in `out`.
pub fn campaign_html(
    out: &Path,
    dir: &Path,
    rows: &[RunSummary],
    left_out: &LeftOut,
    compliance: &[ComplianceRun],
    provenance: &Provenance,
) -> Result<()> {
    let mut h = String::from(HEAD);
    h += &format!(
        "<p>{} run{} merged from {}.</p>",
        rows.len(),
        if rows.len() == 1 { "" } else { "s" },
        esc(&out.display().to_string())
    );
    h += &runs_table(rows);
    h += &design_table(rows);
    h += &calibration_section(out, rows);
    h += &problems(rows, left_out);
    h += &figures(out, dir, rows);
    if !compliance.is_empty() {
        h += &compliance_section(out, compliance);
    }
    h += &provenance_html(provenance);
    h += "</body></html>\n";
    crate::io::write_bytes(&dir.join("report.html"), h.as_bytes())
}

/// A PNG inlined, or a note naming the missing file. A figure drawn at
/// 300 dpi is shown at half its pixels (150 dpi on the screen).
fn img(p: &Path) -> String {
    use base64::Engine;
    std::fs::read(p)
        .map(|b| {
            // The PNG header's width: bytes 16 to 19, big-endian.
            let width = b
                .get(16..20)
                .map_or(0, |w| u32::from_be_bytes([w[0], w[1], w[2], w[3]]));
            format!(
                "<img width=\"{}\" src=\"data:image/png;base64,{}\">",
                width / 2,
                base64::engine::general_purpose::STANDARD.encode(b)
            )
        })
        .unwrap_or_else(|_| format!("<p>(missing figure {})</p>", esc(&p.display().to_string())))
}

/// The campaign table with its legend, each column's meaning on hover.
fn runs_table(rows: &[RunSummary]) -> String {
    let mut h = String::from(
        "<h2>Runs</h2><p>Angles in degrees (the rig's sign: the right roll bends to positive \
          angles), lengths in millimetres. <i>peak</i>: the extreme angle on the pushed side while \
          on; <i>plateau</i>: the settled on-level (median of the last half second on); \
          <i>held</i>: the angle held after the voltage goes off. <i>model_*</i>: the quasi-static \
          model's prediction for the run's parameters; <i>plateau_diff_deg</i> and \
          <i>held_diff_deg</i>: measured minus predicted (on the plateau, as the model is \
          quasi-static). <i>margin</i>: 0 to 1, how far the deciding activation is past its \
          threshold towards the textbook case. Every column: docs/outputs.md.</p><div class=\"wide\"><table><tr>",
    );
    for c in columns() {
        // The column's meaning and unit (docs/outputs.md) on hover.
        let title = crate::io::column_doc("campaign", c.name)
            .map(|d| {
                format!(
                    "{} ({})",
                    d.meaning,
                    if d.unit.is_empty() {
                        "no unit"
                    } else {
                        &d.unit
                    }
                )
            })
            .unwrap_or_default();
        h += &format!("<th title=\"{}\">{}</th>", esc(&title), esc(c.name));
    }
    let keys = crate::summary::meta_keys(rows);
    for k in &keys {
        h += &format!("<th title=\"from the campaign file\">{}</th>", esc(k));
    }
    h += "</tr>";
    for r in rows {
        h += "<tr>";
        for c in columns() {
            let cell = c.cell(r);
            let class = if c.name == "reason" {
                " class=\"text\""
            } else {
                ""
            };
            h += &format!("<td{class}>{}</td>", esc(&cell.show()));
        }
        for k in &keys {
            let v = r.meta.get(k).map_or("-".into(), crate::summary::meta_text);
            h += &format!("<td class=\"text\">{}</td>", esc(&v));
        }
        h += "</tr>";
    }
    h += "</table></div>";
    h
}

/// Each design's trials together (`campaign_designs.*`, column for
/// column): how many, their classes, and the mean and spread of their
/// plateaus and held angles per side.
fn design_table(rows: &[RunSummary]) -> String {
    use polars::prelude::AnyValue;
    let df = crate::summary::designs_table(rows);
    if df.height() == 0 {
        return String::new();
    }
    let mut h = String::from(
        "<h2>Designs</h2><p>Each design over its trials (<i>trials</i>: how many runs): the \
         mean of each side's plateau and held angle, and their standard deviation over the \
         trials (\"-\" under two trials). Degrees; every column: docs/outputs.md \
         (campaign_designs).</p><div class=\"wide\"><table><tr>",
    );
    for c in df.columns() {
        h += &format!("<th>{}</th>", esc(c.name()));
    }
    h += "</tr>";
    for i in 0..df.height() {
        h += "<tr>";
        for c in df.columns() {
            let cell = match c.get(i) {
                Ok(AnyValue::Float64(v)) if c.name().contains("sd") => {
                    crate::summary::Cell::Sd(v).show()
                }
                Ok(AnyValue::Float64(v)) => crate::summary::Cell::Number(v).show(),
                Ok(AnyValue::Null) => "-".to_string(),
                Ok(AnyValue::String(t)) => t.to_string(),
                Ok(v) => v.to_string(),
                Err(_) => "-".to_string(),
            };
            h += &format!("<td>{}</td>", esc(&cell));
        }
        h += "</tr>";
    }
    h += "</table></div>";
    h
}

/// The camera files the runs were measured with: each one's lens model,
/// reprojection RMS, stated uncertainty at the robot and warnings, how
/// many runs used it, and the residuals figure of a calibration the batch
/// made.
fn calibration_section(out: &Path, rows: &[RunSummary]) -> String {
    let mut cams: Vec<(&crate::io::CalibrationRef, usize)> = Vec::new();
    for c in rows
        .iter()
        .filter_map(|r| r.provenance.calibration.as_ref())
    {
        match cams
            .iter_mut()
            .find(|(k, _)| k.path == c.path && k.hash == c.hash)
        {
            Some(k) => k.1 += 1,
            None => cams.push((c, 1)),
        }
    }
    let mut h = String::from("<h2>Calibration</h2>");
    if cams.is_empty() {
        return h + "<p>No run records its camera file.</p>";
    }
    if cams.len() > 1 {
        h += "<p><b>The runs were measured with different camera files.</b></p>";
    }
    for (c, n) in &cams {
        h += &format!(
            "<p>{} ({} run{}): lens model {}, reprojection RMS {:.3} px; stated uncertainty at the \
             robot: plane map ± {:.3} mm, bending angle ± {:.3} deg.</p>",
            esc(&c.path),
            n,
            if *n == 1 { "" } else { "s" },
            esc(&c.model),
            c.rms_px,
            c.plane_uncertainty_mm,
            c.angle_uncertainty_deg
        );
        if c.warnings.is_empty() {
            h += "<p>The calibration gave no warnings.</p>";
        } else {
            h += "<p>Its warnings:</p><ul>";
            for w in &c.warnings {
                h += &format!("<li>{}</li>", esc(w));
            }
            h += "</ul>";
        }
    }
    let residuals = crate::places::ResultsDir::new(out).camera_residuals_png();
    if residuals.is_file() {
        h += &format!(
            "<figure>{}<figcaption>The batch's calibration: each corner's residual as an arrow \
             (scale in the figure), the image cells the corners cover shaded.</figcaption></figure>",
            img(&residuals)
        );
    }
    h
}

/// What was left out as stale or a copy, what failed, and the flagged
/// frames.
fn problems(rows: &[RunSummary], left_out: &LeftOut) -> String {
    let LeftOut {
        failed,
        stale,
        duplicates,
    } = left_out;
    let mut h = String::new();
    if !stale.is_empty() {
        h += &format!(
            "<h2>Stale</h2><p>Left out: results of runs no longer in the campaign: {}.</p>",
            esc(&stale.join(", "))
        );
    }
    if !duplicates.is_empty() {
        h += "<h2>Duplicates</h2><p>Left out: folders holding the results of a video another folder holds (each video counted once):</p><ul>";
        for (copy, kept) in duplicates.iter() {
            h += &format!(
                "<li><b>{}</b>: the same video as {}</li>",
                esc(copy),
                esc(kept)
            );
        }
        h += "</ul>";
    }
    if !failed.is_empty() {
        h += "<h2>Failed</h2><ul>";
        for (run, why) in failed.iter() {
            h += &format!("<li><b>{}</b>: {}</li>", esc(run), esc(why));
        }
        h += "</ul>";
    }
    let flagged: Vec<&RunSummary> = rows.iter().filter(|r| r.frames_flagged > 0).collect();
    if !flagged.is_empty() {
        h += "<h2>Flagged frames</h2><ul>";
        for r in flagged {
            h += &format!(
                "<li>{}: {} frames flagged</li>",
                esc(&r.run),
                r.frames_flagged
            );
        }
        h += "</ul>";
    }
    h
}

/// The campaign's figures (in `dir`), then each run's angle figure.
fn figures(out: &Path, dir: &Path, rows: &[RunSummary]) -> String {
    let mut h = String::from("<h2>Figures</h2>");
    for (f, caption) in [
        ("plateau_vs_c", "Plateau angle against c, a panel per t_B and a series per a: measured points (bars: ± the standard deviation of one activation's plateau, when a side repeats), the model's quasi-static curve."),
        ("plateau_vs_t", "Plateau angle against t_B by measured class, with the threshold angle per t_B (midway between the largest mono-stable and the smallest bi-stable plateau) where the runs bracket it; bars as above."),
        ("measured_vs_predicted", "Measured plateau against the model's quasi-static angle, coloured by measured class, bars as above; the line is equality."),
    ] {
        h += &format!(
            "<figure>{}<figcaption>{}</figcaption></figure>",
            img(&dir.join(format!("{f}.png"))),
            esc(caption)
        );
    }
    h += "<h2>Each run</h2>";
    for r in rows {
        let margin = if r.margin.is_finite() {
            format!("margin {:.2}; ", r.margin)
        } else {
            String::new()
        };
        let design = match r.params() {
            Some(p) => format!(
                "design {} (a = {} mm, c = {} mm, t_B = {} mm)",
                p.name(),
                p.a_mm,
                p.c_mm,
                p.t_mm
            ),
            None => "design not known".into(),
        };
        let mut phases = if r.phases_from.is_empty() {
            String::new()
        } else {
            format!(" Phases from {}.", r.phases_from)
        };
        if !r.meta.is_empty() {
            let meta: Vec<String> = r
                .meta
                .iter()
                .map(|(k, v)| format!("{k} {}", crate::summary::meta_text(v)))
                .collect();
            phases += &format!(" Campaign file: {}.", meta.join(", "));
        }
        h += &format!(
            "<h3>{}: {}</h3><figure>{}<figcaption>{}: {} ({margin}{}); {} of {} frames flagged.{} \
             On-phases shaded by side; peaks as triangles; plateaus and held levels as bars over \
             the windows they are measured in; flagged frames as red crosses along the bottom; \
             the model's plateau and held angle dashed.</figcaption></figure>",
            esc(&r.run),
            esc(&design),
            img(&out.join(&r.run).join("angle.png")),
            esc(&r.run),
            esc(r.class.as_str()),
            esc(&r.reason),
            r.frames_flagged,
            r.frames,
            esc(&phases)
        );
    }
    h
}

/// The compliance runs: their regions' stiffness and their figures.
fn compliance_section(out: &Path, compliance: &[ComplianceRun]) -> String {
    let mut h = String::from(
        "<h2>Compliance</h2><p>Moment of the rope's force about the top plate's centre \
          of mass against the bending angle, loading and unloading apart; the stiffness of \
          each region (split where the slope changes sign) from a linear fit, ± its standard \
          error, and the model's over the same range (0 V, quasi-static).</p>\
          <table><tr><th>run</th><th>branch</th><th>from (deg)</th><th>to (deg)</th>\
          <th>stiffness (N m/deg)</th><th>± (N m/deg)</th><th>model (N m/deg)</th></tr>",
    );
    for c in compliance {
        for r in &c.regions {
            h += &format!(
                "<tr><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{:.4e}</td><td>{:.1e}</td><td>{}</td></tr>",
                esc(&c.run),
                r.branch.as_str(),
                r.from_deg,
                r.to_deg,
                r.stiffness_nm_per_deg,
                r.stiffness_se_nm_per_deg,
                r.predicted_nm_per_deg
                    .map(|p| format!("{p:.4e}"))
                    .unwrap_or_else(|| "-".into())
            );
        }
    }
    h += "</table>";
    for c in compliance {
        h += &format!(
            "<h3>{0}</h3><figure>{1}<figcaption>{0}: moment against angle; load-cell clock \
             offset {2:+.3} s; {3} of {4} frames flagged.</figcaption></figure>",
            esc(&c.run),
            img(&crate::places::ResultsDir::new(out).compliance_png(&c.run)),
            c.log_offset_s,
            c.frames_flagged,
            c.frames
        );
    }
    h
}

/// Text escaped for HTML.
fn esc(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The report's provenance section.
fn provenance_html(provenance: &crate::io::Provenance) -> String {
    let mut h = String::new();
    h += "<h2>Provenance</h2><p>";
    h += &format!(
        "{}, {} UTC; command: <code>{}</code>",
        esc(&provenance.tool),
        esc(&provenance.created),
        esc(&provenance.command.join(" "))
    );
    if let Some(c) = &provenance.calibration {
        h += &format!("<br>calibration: {} (see Calibration)", esc(&c.path));
    }
    h += "</p>";
    h
}
