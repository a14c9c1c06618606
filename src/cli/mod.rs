//! Command-line interface: parses the arguments (`args`), runs the
//! library's job for the command, shows progress and prints the results,
//! and turns errors into messages and exit codes (README, "Exit codes").

mod args;
mod live;
mod model_args;
mod synth_args;

use anyhow::{bail, Context, Result};
use args::{
    AnalyseArgs, BatchArgs, BenchArgs, BoardsArgs, CalibrateArgs, Cli, Command, InspectArgs,
    MergeArgs, ModelAction, ModelArgs, OverlayArgs, SynthArgs,
};
use clap::Parser;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::Mutex;
use tracker::params::RunParams;
use tracker::protocol::Protocol;

/// Runs the CLI; returns the process exit code.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let done = |r: Result<()>| r.map(|()| Exit::Done);
    let result = match &cli.command {
        Command::Synth(a) => done(synth_cmd(a, cli.quiet)),
        Command::Calibrate(a) => done(calibrate_cmd(a, cli.quiet)),
        Command::Analyse(a) => analyse_cmd(a, cli.quiet),
        Command::Bench(a) => done(bench_cmd(a, cli.quiet)),
        Command::Model(a) => done(model_cmd(a, cli.quiet)),
        Command::Batch(a) => batch_cmd(a, cli.quiet),
        Command::Merge(a) => done(merge_cmd(a, cli.quiet)),
        Command::Boards(a) => done(boards_cmd(a)),
        Command::Overlay(a) => done(overlay_cmd(a, cli.quiet)),
        Command::Inspect(a) => done(inspect_cmd(a)),
        Command::Compliance(a) => done(compliance_cmd(a, cli.quiet)),
        Command::Live(a) => live::live_cmd(a, cli.quiet),
        Command::Completions { shell } => {
            use clap::CommandFactory;
            let mut cmd = Cli::command();
            clap_complete::generate(*shell, &mut cmd, "tracker", &mut std::io::stdout());
            Ok(Exit::Done)
        }
    };
    match result {
        Ok(Exit::Done) => 0,
        Ok(Exit::Unclear) => 3,
        Err(e) => {
            eprintln!("tracker: error: {e:#}");
            2
        }
    }
}

/// How a command that ran to the end went: 0, or 3 when the outputs are
/// written but a run's class is `unclear` (README, "Exit codes").
enum Exit {
    Done,
    Unclear,
}

/// A progress bar on stderr when it is a terminal and not `--quiet`.
fn progress(len: u64, quiet: bool, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{msg:>10} [{bar:40}] {pos}/{len} {rate} eta {eta}")
            .expect("valid template")
            .with_key(
                "rate",
                |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{:.0}/s", s.per_sec());
                },
            )
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// A plain log line, unless `--quiet` (schedulers have no terminal).
fn log(quiet: bool, msg: &str) {
    if !quiet {
        eprintln!("{msg}");
    }
}

fn synth_cmd(a: &SynthArgs, quiet: bool) -> Result<()> {
    let opts = a.options()?;
    let frames = opts.total_frames();
    let bar = progress(frames, quiet, "synth");
    let start = std::time::Instant::now();
    let written = tracker::synth::write_campaign(&opts, &|n| bar.inc(n))
        .with_context(|| format!("synthesising into {}", a.out.display()))?;
    bar.finish_and_clear();
    log(
        quiet,
        &format!(
            "synth: wrote {} files into {} ({} runs, {} frames, {:.1} s)",
            written.len(),
            a.out.display(),
            opts.runs.len(),
            frames,
            start.elapsed().as_secs_f64()
        ),
    );
    Ok(())
}

fn calibrate_cmd(a: &CalibrateArgs, quiet: bool) -> Result<()> {
    let rig = tracker::rig::Rig::load(&a.rig)?;
    let job = a.job()?;
    let bar = progress(0, quiet, "frames");
    let done = tracker::pipeline::calibrate(&a.input, &rig, &a.rig, &job, &a.out, &|i, n| {
        bar.set_length(n);
        bar.set_position(i);
    })
    .with_context(|| format!("calibrating from {}", a.input.display()))?;
    bar.finish_and_clear();
    // The summary is the result: printed with --quiet too (its warnings
    // are in it); --quiet drops the progress and the "wrote" lines.
    print!(
        "{}",
        tracker::calibration::summary(&done.cam, &done.det, &rig)
    );
    if quiet {
        for w in &done.cam.warnings {
            eprintln!("warning: {w}");
        }
    } else {
        for p in &done.written {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// The camera file named, with a warning for a twin beside it that is
/// left out.
fn load_camera(path: &std::path::Path) -> Result<tracker::calibration::CameraFile> {
    // The error names the file already.
    let (cam, notes) = tracker::calibration::CameraFile::load_with_notes(path)?;
    for n in notes {
        eprintln!("warning: {n}");
    }
    Ok(cam)
}

fn analyse_cmd(a: &AnalyseArgs, quiet: bool) -> Result<Exit> {
    let id = a.run_id()?;
    let cam = load_camera(&a.calib)?;
    let rig = tracker::rig::Rig::load(&a.rig)?;
    let protocol_file = a
        .protocol
        .clone()
        .or_else(|| Protocol::file_for_video(&a.video));
    let opts = a.run.options(protocol_file.as_deref())?;
    let (voltage, beside) = a.voltage_log(&id);
    if let (Some(v), true) = (&voltage, beside) {
        log(
            quiet,
            &format!(
                "analyse: using the voltage log {} (found beside the runs; --no-voltage to ignore it)",
                v.display()
            ),
        );
    }
    let bar = progress(0, quiet, id.name().as_str());
    let input = tracker::pipeline::RunInput {
        run: id,
        video: a.video.clone(),
        voltage,
        cam: &cam,
        cam_path: &a.calib,
        rig: &rig,
        rig_path: &a.rig,
    };
    let dir = a.out.join(id.name());
    let (track, summary) = tracker::pipeline::process_run(&input, &opts, &dir, &|i, n| {
        bar.set_length(n.max(i) as u64);
        bar.set_position(i as u64);
    })?;
    bar.finish_and_clear();
    if a.overlay {
        write_overlay(&dir, Some(&a.video), &cam, a.run.max_residual, quiet)?;
    }
    if !quiet {
        println!(
            "{}: {} frames, {} flagged, {:.0} frames/s; base plate at {:.3} deg (fit {:.3} mm)",
            id.name(),
            track.frames,
            track.frames_flagged,
            track.frames_per_second,
            track.base_angle_deg,
            track.base_residual_mm
        );
        if let Some(why) = &track.stopped {
            println!("warning: {why}");
        }
        println!("wrote {}", dir.display());
    }
    let summary = summary?;
    print!("{}", summary.text());
    if summary.class == tracker::protocol::Stability::Unclear {
        eprintln!(
            "warning: {}: class unclear: {}",
            summary.run, summary.reason
        );
        return Ok(Exit::Unclear);
    }
    Ok(Exit::Done)
}

fn compliance_cmd(a: &args::ComplianceArgs, quiet: bool) -> Result<()> {
    let cam = load_camera(&a.calib)?;
    let rig = tracker::rig::Rig::load(&a.rig)?;
    let params = match &a.params {
        Some(p) => Some(RunParams::parse(p)?),
        None => tracker::params::RunId::from_file_name(&a.video).map(|id| id.params),
    };
    let model = if a.no_model {
        None
    } else {
        Some(a.model.params()?.0)
    };
    if !(a.max_residual.is_finite() && a.max_residual > 0.0) {
        bail!("--max-residual must be a positive number of millimetres");
    }
    let tracking = tracker::tracking::Options {
        max_residual_mm: a.max_residual,
        ..Default::default()
    };
    let input = tracker::pipeline::ComplianceInput {
        video: a.video.clone(),
        log: a.force.clone(),
        columns: [a.force_columns[0].clone(), a.force_columns[1].clone()],
        rig: &rig,
        rig_path: &a.rig,
        cam: &cam,
        cam_path: &a.calib,
        params,
    };
    let run = input.run();
    let dir = a.out.join(&run);
    let bar = progress(0, quiet, &run);
    let result =
        tracker::pipeline::process_compliance(&input, &tracking, model.as_ref(), &dir, &|i, n| {
            bar.set_length(n.max(i) as u64);
            bar.set_position(i as u64);
        })?;
    bar.finish_and_clear();
    println!(
        "{run}: {} frames, {} flagged; load-cell clock offset {:+.3} s",
        result.frames, result.frames_flagged, result.log_offset_s
    );
    print!("{}", tracker::compliance::regions_text(&result.regions));
    if let Some(e) = &result.model_error {
        eprintln!("warning: the model has no moment curve: {e}");
    }
    log(quiet, &format!("wrote {}", dir.display()));
    Ok(())
}

fn bench_cmd(a: &BenchArgs, quiet: bool) -> Result<()> {
    let dir = match &a.dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("tracker-bench-{}", std::process::id())),
    };
    let videos = tracker::bench::videos(&dir, a.duration, &|m| log(quiet, m))?;
    let exe = std::env::current_exe().context("finding the tracker executable")?;
    let report = tracker::bench::run(&videos, a.rounds, &exe)?;
    print!("{report}");
    if let Some(c) = &a.campaign {
        print!("{}", tracker::bench::batch(c)?);
    }
    if a.live {
        bench_live(&report.videos[0])?;
    }
    Ok(())
}

/// `tracker bench --live`: the live path on the 720p bench run played at
/// its own 30 frames/s and four times faster, its lines to nowhere.
fn bench_live(v: &tracker::bench::VideoReport) -> Result<()> {
    for speed in [1.0, 4.0] {
        let a = args::LiveArgs {
            source: v.video.clone(),
            size: None,
            fps: 30.0,
            pix: "gray".into(),
            exposure_us: None,
            gain: None,
            realtime: true,
            speed,
            json: false,
            udp: None,
            out: None,
            calib: v.calib.clone(),
            rig: v.rig.clone(),
            max_residual: 0.3,
        };
        let s = live::run(&a, &mut std::io::sink())?;
        println!("live at {:.0} frames/s (720p): {}", 30.0 * speed, s.line());
    }
    Ok(())
}

fn model_cmd(a: &ModelArgs, quiet: bool) -> Result<()> {
    match &a.action {
        None => design_cmd(a, quiet),
        Some(ModelAction::Grid { setup, c, a: av, t }) => grid_cmd(setup, av, c, t, quiet),
        Some(action @ ModelAction::Optimise { setup, .. }) => {
            let (p, _) = setup.common.params()?;
            print!(
                "{}",
                tracker::model::optimise(&p, &action.search()?).describe()
            );
            Ok(())
        }
        Some(ModelAction::Moment {
            setup,
            params,
            range,
            step,
        }) => moment_cmd(setup, params, range, *step, quiet),
        Some(ModelAction::Fit {
            campaign,
            free,
            common,
            out,
        }) => fit_cmd(campaign, free, common, out.as_deref(), quiet),
    }
}

/// `tracker model --params`: one design.
fn design_cmd(a: &ModelArgs, quiet: bool) -> Result<()> {
    let (p, preset) = a.setup.common.params()?;
    let out = &a.setup.out;
    let Some(name) = &a.params else {
        bail!("tracker model needs --params (e.g. --params a15c18t135), or a subcommand: grid, optimise, moment, fit");
    };
    let pr = tracker::model::predict(&p, &RunParams::parse(name)?)?;
    print!("{}", pr.describe(&p, preset));
    tracker::report::write_design(out, &pr)?;
    log(
        quiet,
        &format!(
            "wrote {0}/{1}_sweep.png, .svg and {0}/{1}.json",
            out.display(),
            pr.params.name()
        ),
    );
    Ok(())
}

/// `tracker model grid`.
fn grid_cmd(
    setup: &model_args::ModelSetup,
    av: &[f64],
    c: &[f64],
    t: &[f64],
    quiet: bool,
) -> Result<()> {
    use tracker::model;
    let (p, preset) = setup.common.params()?;
    let out = &setup.out;
    for (name, v) in [("--c", c), ("--a", av), ("--t", t)] {
        model_args::check_grid(name, v)?;
    }
    let designs = model::grid_designs(av, c, t);
    let start = std::time::Instant::now();
    let preds = model::predict_all(&p, &designs);
    let secs = start.elapsed().as_secs_f64();
    tracker::report::write_grid(out, &p, preset, &designs, &preds)?;
    print!("{}", model::grid_text(&designs, &preds));
    log(
        quiet,
        &format!(
            "{} designs in {secs:.2} s; wrote {}/predictions.{{parquet,csv,png,svg}}",
            designs.len(),
            out.display()
        ),
    );
    Ok(())
}

/// `tracker model moment`: the holding moment over a range of angles,
/// its table and its regions.
fn moment_cmd(
    setup: &model_args::ModelSetup,
    params: &str,
    range: &[f64],
    step: f64,
    quiet: bool,
) -> Result<()> {
    let (p, preset) = setup.common.params()?;
    let out = &setup.out;
    let d = RunParams::parse(params)?;
    let ordered = range[0].partial_cmp(&range[1]) == Some(std::cmp::Ordering::Less);
    if !(ordered && step.is_finite() && step > 0.0) {
        bail!("--range FROM,TO needs FROM < TO, and --step a positive number of degrees");
    }
    let n = ((range[1] - range[0]) / step).round() as usize;
    if n > 100_000 {
        bail!("--range and --step give {n} angles; at most 100000");
    }
    let angles: Vec<f64> = (0..=n).map(|k| range[0] + k as f64 * step).collect();
    let curve = tracker::model::moment_curve(&p, &d, &angles)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut df = polars::prelude::df!(
        "alpha_deg" => curve.iter().map(|m| m.alpha_deg).collect::<Vec<_>>(),
        "moment_Nm" => curve.iter().map(|m| m.moment_nm).collect::<Vec<_>>(),
    )?;
    let stem = format!("{}_moment", d.name());
    tracker::io::write_table_as(&mut df, out, &stem, "<run>_moment")?;
    let pts: Vec<(f64, f64)> = curve.iter().map(|m| (m.alpha_deg, m.moment_nm)).collect();
    let regions = tracker::compliance::regions(tracker::compliance::Branch::Loading, &pts);
    println!(
        "{}: the moment holding each angle at 0 V, {} preset (no hysteresis: loading and unloading are one curve)",
        d.name(),
        preset.as_str()
    );
    print!("{}", tracker::compliance::regions_text(&regions));
    log(
        quiet,
        &format!("wrote {}/{stem}.{{parquet,csv}}", out.display()),
    );
    Ok(())
}

/// `tracker model fit`: the fit, its tables, fitted.toml and the figure.
fn fit_cmd(
    campaign: &std::path::Path,
    free: &str,
    common: &model_args::ModelCommon,
    out: Option<&std::path::Path>,
    quiet: bool,
) -> Result<()> {
    use tracker::model::{self, fit};
    let (start, _) = common.params()?;
    let free = fit::parse_free(free, &start)?;
    let observed = fit::observations(campaign)?;
    let out = match out {
        Some(o) => o.to_path_buf(),
        None => campaign
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join("fit"),
    };
    let clock = std::time::Instant::now();
    let result = fit::fit(&start, &free, &observed)?;
    let secs = clock.elapsed().as_secs_f64();
    print!("{}", result.describe());
    println!("fit: {secs:.1} s");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut inputs = vec![campaign];
    if let Some(f) = &common.model_file {
        inputs.push(f);
    }
    result.write(&out, secs, &tracker::io::Provenance::new(&inputs, None))?;
    let distinct = |f: fn(&fit::Observed) -> f64| {
        let mut v: Vec<f64> = result.runs.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (a, t, c) = (
        distinct(|o| o.params.a_mm),
        distinct(|o| o.params.t_mm),
        distinct(|o| o.params.c_mm),
    );
    let range = (c[0], c[c.len() - 1]);
    let curves = |p| model::plateau_curves(p, &a, &t, range, 24);
    let points: Vec<tracker::report::Plateau> = result
        .runs
        .iter()
        .map(|o| tracker::report::Plateau {
            a_mm: o.params.a_mm,
            c_mm: o.params.c_mm,
            t_mm: o.params.t_mm,
            deg: o.plateau_deg,
            sd_deg: o.sd_deg,
        })
        .collect();
    tracker::report::fit_figure(
        &out.join("fit_peak_vs_c"),
        &points,
        &curves(&result.start),
        &curves(&result.fitted),
    )?;
    log(
        quiet,
        &format!(
            "wrote {0}/fit.json, {0}/fit_runs.{{parquet,csv}}, {0}/fitted.toml, {0}/fit_peak_vs_c.{{png,svg}}",
            out.display()
        ),
    );
    Ok(())
}

/// Progress of a batch: a bar per active run under one overall, or plain
/// log lines when stderr is not a terminal.
struct BatchProgress {
    multi: MultiProgress,
    overall: ProgressBar,
    bars: Mutex<HashMap<String, ProgressBar>>,
    start: std::time::Instant,
    quiet: bool,
}

impl BatchProgress {
    fn new(runs: usize, quiet: bool) -> BatchProgress {
        let multi = MultiProgress::new();
        let terminal = !quiet && std::io::stderr().is_terminal();
        if !terminal {
            multi.set_draw_target(ProgressDrawTarget::hidden());
        }
        // Every bar draws through `multi` (one redraw, no bar left frozen on
        // the screen), and log lines go above the bars (`line`).
        let overall = multi.add(ProgressBar::new(runs as u64));
        overall.set_style(progress(0, true, "").style());
        overall.set_message("runs");
        BatchProgress {
            multi,
            overall,
            bars: Mutex::new(HashMap::new()),
            start: std::time::Instant::now(),
            quiet,
        }
    }

    /// A log line above the bars (a plain line without a terminal).
    fn line(&self, msg: &str) {
        if self.multi.is_hidden() {
            log(self.quiet, msg);
        } else {
            let _ = self.multi.println(msg);
        }
    }

    /// Told (run, frame, frames) as runs go, and (run, 1, 1) when one ends.
    fn update(&self, run: &str, i: usize, n: usize) {
        let mut b = self.bars.lock().expect("not poisoned");
        if i == n && n == 1 {
            if let Some(bar) = b.remove(run) {
                bar.finish_and_clear();
                self.multi.remove(&bar);
            }
            self.overall.inc(1);
            let secs = self.start.elapsed().as_secs_f64();
            self.line(&format!("batch: {run} done ({secs:.0} s)"));
            return;
        }
        let bar = b.entry(run.to_string()).or_insert_with(|| {
            self.multi
                .insert_before(&self.overall, progress(n as u64, true, run))
        });
        bar.set_length(n.max(i) as u64);
        bar.set_position(i as u64);
    }
}

fn batch_cmd(a: &BatchArgs, quiet: bool) -> Result<Exit> {
    use tracker::batch::{self, Shard};
    let lay = batch::layout(&a.campaign)?;
    let _lock = batch::OutLock::acquire(&a.out)?;
    let rig_path = a.rig.clone().unwrap_or_else(|| lay.rig.clone());
    let rig = tracker::rig::Rig::load(&rig_path)?;
    for p in &lay.problems {
        log(quiet, &format!("batch: {p}"));
    }
    let shard = a.shard.as_deref().map(Shard::parse).transpose()?;
    let (cam_path, calibrated) =
        batch::campaign_calibration(&lay, a.calib.as_deref(), &a.out, &rig, &rig_path)?;
    if calibrated {
        log(
            quiet,
            &format!(
                "batch: calibrated from {} into {}",
                lay.frames.display(),
                cam_path.display()
            ),
        );
    }
    let cam = load_camera(&cam_path)?;
    let protocol_file = a
        .protocol
        .clone()
        .or_else(|| Protocol::file_for_campaign(&a.campaign));
    let opts = batch::CampaignOptions {
        out: a.out.clone(),
        jobs: a.jobs()?,
        force: a.force,
        shard,
        run: a.run.options(protocol_file.as_deref())?,
    };
    let shown = BatchProgress::new(batch::shard_jobs(&lay.jobs, shard).len(), quiet);
    let outcome = batch::run_campaign(
        &lay.jobs,
        &cam,
        &cam_path,
        &rig,
        &rig_path,
        &opts,
        &|r, i, n| shown.update(r, i, n),
    );
    shown.overall.finish_and_clear();
    let secs = shown.start.elapsed().as_secs_f64();
    log(
        quiet,
        &format!(
            "batch: {} analysed, {} up to date, {} failed in {secs:.1} s ({:.0} frames/s)",
            outcome.done.len(),
            outcome.skipped.len(),
            outcome.failed.len(),
            outcome.frames as f64 / secs.max(1e-9)
        ),
    );
    let compliance = batch::compliance_jobs(&a.campaign);
    let compliance_failed = if shard.is_none() && !compliance.is_empty() {
        let (mp, _) = a.run.model.params()?;
        batch::run_compliance(
            &compliance,
            &batch::ComplianceSetup {
                cam: &cam,
                cam_path: &cam_path,
                rig: &rig,
                rig_path: &rig_path,
                tracking: &opts.run.tracking,
                model: &mp,
                out: &a.out,
            },
            &|r| {
                log(
                    quiet,
                    &format!(
                        "batch: compliance {}: {} region(s)\n{}",
                        r.run,
                        r.regions.len(),
                        tracker::compliance::regions_text(&r.regions).trim_end()
                    ),
                )
            },
        )
    } else {
        Vec::new()
    };
    let names: Vec<String> = lay.jobs.iter().map(|j| j.run.name()).collect();
    // Compliance results are always re-merged into the report.
    let merged = compliance.is_empty()
        && a.out.join("report.html").is_file()
        && batch::table_lists(&a.out, &names);
    let mut unclear = Vec::new();
    if shard.is_none() && (!outcome.done.is_empty() || !outcome.failed.is_empty() || !merged) {
        let (mp, _) = a.run.model.params()?;
        let merged = batch::merge(&a.out, &outcome.failed, Some(&mp), Some(&names))?;
        print_campaign(&merged, &a.out, quiet);
        unclear = merged
            .rows
            .iter()
            .filter(|r| r.class == tracker::protocol::Stability::Unclear)
            .map(|r| r.run.clone())
            .collect();
    }
    for (run, why) in outcome.failed.iter().chain(&compliance_failed) {
        eprintln!("tracker: run {run} failed: {why}");
    }
    if !outcome.failed.is_empty() || !lay.problems.is_empty() || !compliance_failed.is_empty() {
        anyhow::bail!(
            "{} run(s) failed, {} compliance run(s) failed, {} file(s) not usable",
            outcome.failed.len(),
            compliance_failed.len(),
            lay.problems.len()
        );
    }
    if !unclear.is_empty() {
        eprintln!(
            "warning: class unclear for {} run(s): {} (reasons in campaign.csv and report.html)",
            unclear.len(),
            unclear.join(", ")
        );
        return Ok(Exit::Unclear);
    }
    Ok(Exit::Done)
}

fn print_campaign(m: &tracker::batch::Merged, out: &std::path::Path, quiet: bool) {
    if !m.stale.is_empty() {
        eprintln!(
            "warning: left out of the campaign table, as their runs are no longer in the campaign: {}",
            m.stale.join(", ")
        );
    }
    print!("{}", tracker::summary::campaign_text(&m.rows));
    if !quiet {
        println!(
            "wrote {}/campaign.{{parquet,csv}}, figures and report.html",
            out.display()
        );
    }
}

/// Draws a finished run's overlay video, with a progress bar.
fn write_overlay(
    dir: &std::path::Path,
    video: Option<&std::path::Path>,
    cam: &tracker::calibration::CameraFile,
    max_residual: f64,
    quiet: bool,
) -> Result<()> {
    let bar = progress(0, quiet, "overlay");
    let start = std::time::Instant::now();
    let out = tracker::report::write_overlay(dir, video, cam, max_residual, &|i, n| {
        bar.set_length(n.max(i) as u64);
        bar.set_position(i as u64);
    })
    .with_context(|| format!("the overlay of {}", dir.display()))?;
    bar.finish_and_clear();
    log(
        quiet,
        &format!(
            "overlay: wrote {} in {:.1} s",
            out.display(),
            start.elapsed().as_secs_f64()
        ),
    );
    Ok(())
}

fn inspect_cmd(a: &InspectArgs) -> Result<()> {
    if let Some(t) = a.t {
        if !(t.is_finite() && t >= 0.0) {
            bail!("--t must be a time in seconds from 0, not {t}");
        }
    }
    let cam = load_camera(&a.calib)?;
    let rig = tracker::rig::Rig::load(&a.rig)?;
    let frame = tracker::source::Source::open(&a.video, a.fps)?.frame_at(&a.video, a.frame, a.t)?;
    let ins =
        tracker::tracking::inspect_frame(frame.image(), &a.video, &cam, &a.calib, &rig, &a.rig)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| std::path::PathBuf::from(format!("inspect-{}.png", frame.index)));
    tracker::report::inspection_png(frame.image(), &ins, &out)?;
    println!(
        "{} frame {} (t {:.3} s)",
        a.video.display(),
        frame.index,
        frame.t_s
    );
    print!("{}", tracker::tracking::inspection_table(&ins));
    println!("wrote {}", out.display());
    Ok(())
}

fn overlay_cmd(a: &OverlayArgs, quiet: bool) -> Result<()> {
    let track = a.dir.join("track.json");
    let calib = match &a.calib {
        Some(c) => c.clone(),
        None => {
            let text = std::fs::read_to_string(&track).with_context(|| {
                format!(
                    "{}: no track.json (is this a results folder of `tracker analyse`?)",
                    a.dir.display()
                )
            })?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a track file", track.display()))?;
            match v["calibration"].as_str() {
                Some(c) => std::path::PathBuf::from(c),
                None => bail!("{}: names no calibration; give --calib", track.display()),
            }
        }
    };
    let cam = load_camera(&calib)?;
    write_overlay(&a.dir, a.video.as_deref(), &cam, a.max_residual, quiet)
}

fn boards_cmd(a: &BoardsArgs) -> Result<()> {
    use tracker::report::boards;
    let paper = boards::Paper::parse(&a.paper).context("--paper")?;
    let rig = tracker::rig::Rig::load(&a.rig)?;
    let written = boards::write_boards(&rig, &a.out, paper)
        .with_context(|| format!("boards of {}", a.rig.display()))?;
    for f in written {
        println!("wrote {}", f.display());
    }
    println!(
        "print at 100 % scale, then check the {} mm scale bar with a ruler",
        boards::SCALE_BAR_MM
    );
    Ok(())
}

fn merge_cmd(a: &MergeArgs, quiet: bool) -> Result<()> {
    let (mp, _) = a.model.params()?;
    let _lock = tracker::batch::OutLock::acquire(&a.out)?;
    let merged = tracker::batch::merge(&a.out, &[], Some(&mp), None)?;
    print_campaign(&merged, &a.out, quiet);
    Ok(())
}
