//! Command-line interface: takes the parsed and validated arguments
//! (`crate::flags`), runs the library's job for the command, shows
//! progress and prints the results, and turns errors into messages and
//! exit codes
//! (docs/cycles.md, "Exit codes"). No pipeline work happens here.

/// `print!` to stdout; when its reader has gone (`tracker ... | head`),
/// the command ends quietly (as ripgrep does), its outputs already written.
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::progress::stdout(format_args!($($t)*)) };
}

/// `println!` to stdout, as `out!`.
macro_rules! outln {
    () => { out!("\n") };
    ($($t:tt)*) => { out!("{}\n", format_args!($($t)*)) };
}

mod batch;
mod live;
mod model;
mod progress;
mod selfsense;

use crate::flags::{
    AnalyseArgs, BenchArgs, BoardsArgs, CalibrateArgs, Cli, Command, ComplianceArgs, InitArgs,
    InspectArgs, OverlayArgs, SynthArgs,
};
use anyhow::{Context, Result};
use clap::Parser;
use progress::{log, Bar};
use std::path::Path;

/// Runs the CLI; returns the process exit code.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let q = cli.quiet;
    let done = |r: Result<()>| r.map(|()| Exit::Done);
    let result = match &cli.command {
        Command::Init(a) => done(init_cmd(a)),
        Command::Synth(a) => done(synth_cmd(a, q)),
        Command::Calibrate(a) => done(calibrate_cmd(a, q)),
        Command::Analyse(a) => analyse_cmd(a, q),
        Command::Bench(a) => done(bench_cmd(a, q)),
        Command::Model(a) => done(model::model_cmd(a, q)),
        Command::Batch(a) => batch::batch_cmd(a, q),
        Command::Merge(a) => done(batch::merge_cmd(a, q)),
        Command::Boards(a) => done(boards_cmd(a)),
        Command::Overlay(a) => done(overlay_cmd(a, q)),
        Command::Inspect(a) => done(inspect_cmd(a)),
        Command::Compliance(a) => done(compliance_cmd(a, q)),
        Command::Live(a) => live::live_cmd(a, q),
        Command::Selfsense(a) => done(selfsense::selfsense_cmd(a, q)),
        Command::Completions { shell } => {
            use clap::CommandFactory;
            let mut cmd = Cli::command();
            let mut script = Vec::new();
            clap_complete::generate(*shell, &mut cmd, "tracker", &mut script);
            out!("{}", String::from_utf8_lossy(&script));
            Ok(Exit::Done)
        }
    };
    match result {
        Ok(Exit::Done) => 0,
        Ok(Exit::Unclear) => 3,
        Err(e) => {
            eprintln!("tracker: error: {}", message(&e));
            2
        }
    }
}

/// An error and its causes, each said once: a cause its context already
/// quotes (an OS error inside a file's message) is not repeated.
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// How a command that ran to the end went: 0, or 3 when the outputs are
/// written but a run's class is `unclear` (docs/cycles.md, "Exit codes").
enum Exit {
    Done,
    Unclear,
}

fn synth_cmd(a: &SynthArgs, quiet: bool) -> Result<()> {
    let opts = a.options()?;
    let frames = opts.total_frames();
    let bar = Bar::new(frames, quiet, "synth");
    let start = std::time::Instant::now();
    let written = tracker::synth::write_campaign(&opts, &|n| bar.inc(n))
        .with_context(|| format!("synthesising into {}", a.out.display()))?;
    bar.finish();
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
    let plan = a.plan()?;
    let (rig, input) = (&plan.rig, &plan.input);
    let bar = Bar::new(0, quiet, "frames");
    let done = tracker::pipeline::calibrate(input, rig, &plan.job, &plan.out, &|i, n| bar.at(i, n))
        .with_context(|| format!("calibrating from {}", input.display()))?;
    bar.finish();
    // The summary is the result: printed with --quiet too (its warnings
    // are in it); --quiet drops the progress and the "wrote" lines.
    out!(
        "{}",
        tracker::calibration::summary(&done.cam, &done.det, rig)
    );
    if quiet {
        for w in &done.cam.warnings {
            eprintln!("warning: {w}");
        }
    } else {
        for p in &done.written {
            outln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// The camera file named, with a warning for a twin beside it that is
/// left out.
fn load_camera(path: &Path) -> Result<tracker::io::Loaded<tracker::calibration::CameraFile>> {
    // The error names the file already.
    let (cam, notes) = tracker::calibration::CameraFile::load_with_notes(path)?;
    warn(&notes);
    Ok(cam)
}

/// Each of `warnings` on its own line of standard error.
fn warn(warnings: &[String]) {
    for w in warnings {
        eprintln!("warning: {w}");
    }
}

fn analyse_cmd(a: &AnalyseArgs, quiet: bool) -> Result<Exit> {
    let plan = a.plan()?;
    warn(&plan.setup.warnings);
    for n in &plan.notes {
        log(quiet, n);
    }
    let name = &plan.spec.name;
    let bar = Bar::new(0, quiet, name);
    let held = tracker::io::FolderLock::shared(&plan.out)?;
    let run = held.run(name)?;
    let dir = run.dir().to_path_buf();
    let done = tracker::pipeline::process_run(&plan.input(), &plan.opts, &run, None, &|i, n| {
        bar.at(i as u64, n as u64)
    })?;
    bar.finish();
    warn(&done.warnings);
    let track = &done.track;
    if let Some(max) = plan.overlay {
        let run = (track, &done.summary);
        let video = Some(plan.spec.video.path());
        write_overlay(run, &dir, video, &plan.setup.cam, max, quiet)?;
    }
    if !quiet {
        outln!(
            "{}: {} frames, {} flagged, {:.0} frames/s; base plate at {:.3} deg (fit {:.3} mm)",
            name,
            track.frames,
            track.frames_flagged,
            track.frames_per_second,
            track.base_angle_deg,
            track.base_residual_mm
        );
        if let Some(why) = &track.stopped {
            outln!("warning: {why}");
        }
        outln!("wrote {}", dir.display());
    }
    let summary = &done.summary;
    out!("{}", summary.text());
    if summary.class == tracker::protocol::Stability::Unclear {
        eprintln!(
            "warning: {}: class unclear: {}",
            summary.run, summary.reason
        );
        return Ok(Exit::Unclear);
    }
    Ok(Exit::Done)
}

fn compliance_cmd(a: &ComplianceArgs, quiet: bool) -> Result<()> {
    let plan = a.plan()?;
    warn(&plan.warnings);
    let input = plan.input();
    let run = input.run()?;
    let held = tracker::io::FolderLock::shared(&plan.out)?;
    let lock = held.run(&run)?;
    let dir = lock.dir().to_path_buf();
    let bar = Bar::new(0, quiet, &run);
    let result = tracker::pipeline::process_compliance(
        &input,
        &plan.tracking,
        plan.model.as_ref(),
        &lock,
        &|i, n| bar.at(i as u64, n as u64),
    )?;
    bar.finish();
    out!("{}", result.text());
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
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
    // The campaign is checked before anything is rendered.
    if let Some(c) = &a.campaign {
        tracker::batch::discover(c)?;
    }
    let videos = tracker::bench::videos(&dir, a.duration, &|m| log(quiet, m))?;
    let exe = std::env::current_exe().context("finding the tracker executable")?;
    let report = tracker::bench::run(&videos, a.rounds, &exe)?;
    out!("{report}");
    if let Some(c) = &a.campaign {
        out!("{}", tracker::bench::batch(c)?);
    }
    if a.live {
        out!("{}", tracker::bench::live(&report.videos[0])?);
    }
    Ok(())
}

/// Draws a finished run's overlay video, with a progress bar.
fn write_overlay(
    run: (&tracker::tracking::Track, &tracker::summary::RunSummary),
    dir: &Path,
    video: Option<&Path>,
    cam: &tracker::calibration::CameraFile,
    max_residual: f64,
    quiet: bool,
) -> Result<()> {
    let bar = Bar::new(0, quiet, "overlay");
    let start = std::time::Instant::now();
    let out = tracker::report::write_overlay(run, dir, video, cam, max_residual, &|i, n| {
        bar.at(i as u64, n as u64)
    })
    .with_context(|| format!("the overlay of {}", dir.display()))?;
    bar.finish();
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
    let loaded = a.setup.files(Some(&a.video)).load()?;
    warn(&loaded.warnings);
    let frame = tracker::source::Source::open(&a.video, a.fps)?.frame_at(&a.video, a.frame, a.t)?;
    let video = tracker::io::Origin::File(a.video.clone());
    let ins = tracker::tracking::inspect_frame(frame.image(), &video, &loaded.setup())?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| format!("inspect-{}.png", frame.index).into());
    tracker::report::inspection_png(frame.image(), &ins, &out)?;
    outln!(
        "{} frame {} (t {:.3} s)",
        a.video.display(),
        frame.index,
        frame.t_s
    );
    out!("{}", tracker::tracking::inspection_table(&ins));
    outln!("wrote {}", out.display());
    Ok(())
}

fn overlay_cmd(a: &OverlayArgs, quiet: bool) -> Result<()> {
    let track = tracker::tracking::Track::load(&a.dir)?;
    let _held = tracker::io::hold_run_folder(&a.dir)?;
    let summary =
        tracker::summary::RunSummary::load(&tracker::places::RunDir::new(&a.dir).summary())?;
    let calib = a
        .calib
        .clone()
        .unwrap_or_else(|| track.calibration.clone().into());
    let cam = load_camera(&calib)?;
    let (video, max) = (a.video.as_deref(), a.flagging.max_residual);
    write_overlay((&track, &summary), &a.dir, video, &cam, max, quiet)
}

fn init_cmd(a: &InitArgs) -> Result<()> {
    let d = tracker::batch::init(&a.dir, a.paper)?;
    for p in &d.written {
        outln!("wrote {}", p.display());
    }
    for p in &d.kept {
        outln!("kept {} (already there)", p.display());
    }
    match &d.missing {
        None => outln!(
            "campaign.toml lists {} video(s), {} with their design from the name; fill in the others' params",
            d.videos,
            d.named
        ),
        Some(m) if m.without_params.is_empty() && m.unlisted.is_empty() => {
            outln!("campaign.toml: every run has its design and every video here is listed")
        }
        Some(m) => {
            if !m.without_params.is_empty() {
                outln!(
                    "campaign.toml: runs with no design yet (params = \"\": measured without the model): {}",
                    m.without_params.join(", ")
                );
            }
            if !m.unlisted.is_empty() {
                outln!(
                    "campaign.toml does not list these videos of the folder (add a [[run]] each): {}",
                    m.unlisted.join(", ")
                );
            }
        }
    }
    outln!(
        "next: print boards/*.pdf at 100 %, measure them, edit rig.toml to your rig, put the calibration stills in stills/, then `tracker batch {}`",
        a.dir.display()
    );
    Ok(())
}

fn boards_cmd(a: &BoardsArgs) -> Result<()> {
    use tracker::report::boards;
    let rig = tracker::rig::Rig::load(&a.rig)?;
    let written = boards::write_boards(&rig, &a.out, a.paper)
        .with_context(|| format!("boards of {}", a.rig.display()))?;
    for f in written {
        outln!("wrote {}", f.display());
    }
    outln!(
        "print at 100 % scale (no \"fit to page\"), then measure with a ruler: the {} mm scale bar, one square of each board, and the dots' distance on {}.pdf; each must be what its page says",
        boards::SCALE_BAR_MM,
        boards::MARKER_PAGE
    );
    Ok(())
}
