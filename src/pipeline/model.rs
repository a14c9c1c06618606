//! `tracker model moment` and `tracker model fit` with their outputs: the
//! holding moment over a range of angles as a table with its stiffness
//! regions, and the model fitted to a campaign table with its tables,
//! `fitted.toml` and figure.

use crate::compliance::{self, Branch, Region};
use crate::error::{Error, Result};
use crate::io::Loaded;
use crate::model::fit::{self, Fit, FreeSpec};
use crate::model::{ModelParams, MomentPoint};
use crate::params::RunParams;
use std::path::{Path, PathBuf};

/// A design's holding moment at 0 V over a range of angles.
pub struct Moment {
    pub curve: Vec<MomentPoint>,
    pub regions: Vec<Region>,
    /// The table written, without its `.parquet` / `.csv` ending.
    pub table: PathBuf,
}

/// The largest number of angles a moment curve is solved at.
pub const MOMENT_ANGLES_MAX: usize = 100_000;

/// The moment holding each angle of `from..=to` (degrees, every `step`),
/// its regions, and `<out>/<design>_moment.{parquet,csv}`.
pub fn moment(
    p: &ModelParams,
    d: &RunParams,
    (from, to): (f64, f64),
    step: f64,
    out: &Path,
) -> Result<Moment> {
    if !(from < to && step.is_finite() && step > 0.0) {
        return Err(Error::invalid(
            format!("angles {from} to {to} every {step}"),
            "needs FROM < TO and a positive step (degrees)",
        ));
    }
    let n = ((to - from) / step).round() as usize;
    if n > MOMENT_ANGLES_MAX {
        return Err(Error::invalid(
            format!("angles {from} to {to} every {step}"),
            format!("{n} angles; at most {MOMENT_ANGLES_MAX}"),
        ));
    }
    let angles: Vec<f64> = (0..=n).map(|k| from + k as f64 * step).collect();
    let curve = crate::model::moment_curve(p, d, &angles)?;
    let stem = format!("{}_moment", d.name());
    let mut df = polars::prelude::df!(
        "alpha_deg" => curve.iter().map(|m| m.alpha_deg).collect::<Vec<_>>(),
        "moment_Nm" => curve.iter().map(|m| m.moment_nm).collect::<Vec<_>>(),
    )
    .map_err(|source| Error::Table {
        path: out.join(&stem),
        source,
    })?;
    let pts: Vec<(f64, f64)> = curve.iter().map(|m| (m.alpha_deg, m.moment_nm)).collect();
    let regions = compliance::regions(Branch::Loading, &pts);
    let held = crate::io::FolderLock::shared(out)?;
    let staged = crate::io::StagedFiles::new(&held, &stem)?;
    crate::io::write_table_as(&mut df, staged.path(), &stem, "<run>_moment")?;
    let figure = crate::report::ComplianceFigure {
        run: &d.name(),
        samples: &[],
        regions: &regions,
        model: &pts,
    };
    crate::report::write_figure(&staged.path().join(&stem), &figure)?;
    staged.commit()?;
    Ok(Moment {
        regions,
        curve,
        table: out.join(stem),
    })
}

/// A finished fit, how long it took, and the folder it was written to.
pub struct FitOutput {
    pub fit: Fit,
    pub seconds: f64,
    pub out: PathBuf,
}

/// Fits the `free` parameters of `start` to the campaign table `table`
/// (`campaign.parquet` or `.csv`), and writes `fit.json`,
/// `fit_runs.{parquet,csv}`, `fitted.toml` and `fit_plateau_vs_c.{png,svg,pdf}`
/// into `out` (default: `fit/` beside the table). The starting model's
/// file, when it has one, is in the provenance.
pub fn fit_campaign(
    table: &Path,
    start: &Loaded<ModelParams>,
    free: &[FreeSpec],
    out: Option<&Path>,
) -> Result<FitOutput> {
    let free = fit::free_parameters(free, start)?;
    let observed = observations(table)?;
    let out = match out {
        Some(o) => o.to_path_buf(),
        None => table.parent().unwrap_or(Path::new(".")).join("fit"),
    };
    let clock = std::time::Instant::now();
    let result = fit::fit(start, &free, &observed)?;
    let seconds = clock.elapsed().as_secs_f64();
    let held = crate::io::FolderLock::shared(&out)?;
    let staged = crate::io::StagedFiles::new(&held, "fit")?;
    let mut inputs = vec![observed.input()];
    inputs.extend(start.origin().file().is_some().then(|| start.input()));
    result.write(
        staged.path(),
        seconds,
        &crate::io::Provenance::new(inputs, None),
    )?;
    let designs: Vec<RunParams> = result.runs.iter().map(|o| o.params).collect();
    let points: Vec<crate::report::Plateau> = result
        .runs
        .iter()
        .map(|o| crate::report::Plateau {
            a_mm: o.params.a_mm,
            c_mm: o.params.c_mm,
            t_mm: o.params.t_mm,
            deg: o.plateau_deg,
            sd_deg: o.sd_deg,
            latched_sides: None,
        })
        .collect();
    crate::report::fit_figure(
        &staged.path().join("fit_plateau_vs_c"),
        &points,
        &crate::model::campaign_curves(&result.start, &designs),
        &crate::model::campaign_curves(&result.fitted, &designs),
    )?;
    staged.commit()?;
    Ok(FitOutput {
        fit: result,
        seconds,
        out,
    })
}

/// The runs of a campaign table as the fit uses them: each run's plateau,
/// held angle and plateau sd as its summary defines them
/// (`summary::Sides`), checked (`fit::check_observations`).
fn observations(table: &Path) -> Result<Loaded<Vec<fit::Observed>>> {
    let rows = crate::summary::read_campaign(table)?.map(|rows| {
        rows.into_iter()
            .map(|r| fit::Observed {
                plateau_deg: r.sides.plateau(),
                held_deg: r.sides.held(),
                sd_deg: r.sides.plateau_sd(),
                run: r.run,
                params: r.params,
                class: r.class,
            })
            .collect::<Vec<_>>()
    });
    fit::check_observations(&rows, table)?;
    Ok(rows)
}
