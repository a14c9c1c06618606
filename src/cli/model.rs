//! `tracker model`: one design, a grid, the best design, the holding
//! moment, and the fit to a campaign, each run by the library and printed.

use super::progress::log;
use crate::flags::{ModelAction, ModelArgs, ModelSetup};
use anyhow::{bail, Result};

pub(super) fn model_cmd(a: &ModelArgs, quiet: bool) -> Result<()> {
    match &a.action {
        None => design_cmd(a, quiet),
        Some(ModelAction::Grid { setup, c, a: av, t }) => grid_cmd(setup, av, c, t, quiet),
        Some(ModelAction::Optimise { setup, search }) => {
            let p = setup.common.params()?;
            out!(
                "{}",
                tracker::model::optimise(&p, &search.search())?.describe()
            );
            Ok(())
        }
        Some(ModelAction::Moment {
            setup,
            params,
            range,
            step,
        }) => {
            let p = setup.common.params()?;
            let m = tracker::pipeline::moment(&p, params, *range, *step, &setup.out)?;
            outln!(
                "{}: the moment holding each angle at 0 V, {} preset (no hysteresis: loading and unloading are one curve)",
                params.name(),
                setup.common.preset.as_str()
            );
            out!("{}", tracker::compliance::regions_text(&m.regions));
            log(
                quiet,
                &format!("wrote {}.{{parquet,csv,png,svg,pdf}}", m.table.display()),
            );
            Ok(())
        }
        Some(ModelAction::Fit {
            campaign,
            free,
            common,
            out,
        }) => {
            let start = common.params()?;
            let done = tracker::pipeline::fit_campaign(campaign, &start, free, out.as_deref())?;
            out!("{}", done.fit.describe());
            outln!("fit: {:.1} s", done.seconds);
            log(
                quiet,
                &format!(
                    "wrote {0}/fit.json, {0}/fit_runs.{{parquet,csv}}, {0}/fitted.toml, {0}/fit_plateau_vs_c.{{png,svg,pdf}}",
                    done.out.display()
                ),
            );
            Ok(())
        }
    }
}

/// `tracker model --params`: one design.
fn design_cmd(a: &ModelArgs, quiet: bool) -> Result<()> {
    let p = a.setup.common.params()?;
    let out = &a.setup.out;
    let Some(design) = &a.params else {
        bail!("tracker model needs --params (e.g. --params a15c18t135), or a subcommand: grid, optimise, moment, fit");
    };
    let pr = tracker::model::predict(&p, design)?;
    out!("{}", pr.describe(&p, a.setup.common.preset));
    tracker::report::write_design(out, &pr)?;
    log(
        quiet,
        &format!(
            "wrote {0}/{1}_sweep.{{png,svg,pdf}} and {0}/{1}.json",
            out.display(),
            pr.params.name()
        ),
    );
    Ok(())
}

/// `tracker model grid`.
fn grid_cmd(setup: &ModelSetup, av: &[f64], c: &[f64], t: &[f64], quiet: bool) -> Result<()> {
    use tracker::model;
    let p = setup.common.params()?;
    let out = &setup.out;
    let designs = model::grid_designs(av, c, t);
    let start = std::time::Instant::now();
    let preds = model::predict_all(&p, &designs);
    let secs = start.elapsed().as_secs_f64();
    tracker::report::write_grid(out, &p, setup.common.preset, &designs, &preds)?;
    out!("{}", model::grid_text(&designs, &preds));
    log(
        quiet,
        &format!(
            "{} designs in {secs:.2} s; wrote {}/predictions.{{parquet,csv,png,svg,pdf}}",
            designs.len(),
            out.display()
        ),
    );
    Ok(())
}
