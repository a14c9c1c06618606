//! `tracker selfsense fit|predict`: the library's fit and prediction run,
//! and their results printed.

use super::progress::{log, Bar};
use crate::flags::{Action, SelfsenseArgs};
use anyhow::Result;
use tracker::selfsense::RollGeometry;

pub(super) fn selfsense_cmd(a: &SelfsenseArgs, quiet: bool) -> Result<()> {
    match &a.action {
        Action::Fit {
            out,
            capacitance,
            columns,
            model,
        } => {
            let req = tracker::batch::SelfsenseRequest {
                out: out.clone(),
                logs: capacitance.clone(),
                columns: columns.capacitance_columns.clone(),
                unit: columns.capacitance_unit,
                geometry: RollGeometry::of(&*model.params()?),
            };
            let bar = Bar::new(0, quiet, "selfsense");
            let done = tracker::batch::selfsense_fit(&req, &|i, n| bar.at(i, n))?;
            bar.finish();
            for why in &done.skipped {
                eprintln!("warning: left out {why}");
            }
            out!("{}", done.calibration.text());
            log(quiet, &format!("wrote {}", done.dir.display()));
        }
        Action::Predict {
            log: path,
            map,
            params,
            out,
            force,
            columns,
        } => {
            let req = tracker::pipeline::PredictRequest {
                log: path.clone(),
                columns: columns.capacitance_columns.clone(),
                unit: columns.capacitance_unit,
                map: map.clone(),
                design: params.map(|id| id.params),
                out: out.clone(),
                force: *force,
            };
            let done = tracker::pipeline::selfsense_predict(&req)?;
            for w in &done.warnings {
                eprintln!("warning: {w}");
            }
            let d = &done.prediction.drift;
            let se = done.map_errors.drift_total_se(d);
            outln!(
                "{}: {} samples; drift {:+.3} ± {:.3} % a minute",
                done.design.name(),
                done.prediction.samples.len(),
                100.0 * d.per_min,
                100.0 * se
            );
            log(quiet, &format!("wrote {}", done.dir.display()));
        }
    }
    Ok(())
}
