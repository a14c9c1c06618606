//! `tracker live`: the capture run by the library (`tracker::live`), its
//! lines on stdout, and its end printed.

use super::{log, warn, Exit};
use crate::flags::LiveArgs;
use anyhow::{bail, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use tracker::live::{LineFormat, LiveOptions, SampleSource};

/// Set when Ctrl-C is pressed: the stream then ends as its source would.
fn stop_on_ctrl_c() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let set = stop.clone();
    // A second handler (a second live in one process) is not needed.
    let _ = ctrlc::set_handler(move || set.store(true, Ordering::SeqCst));
    stop
}

/// `tracker live --capacitance`: the angle from capacitance alone.
fn sense_cmd(a: &LiveArgs, source: SampleSource, format: LineFormat) -> Result<Exit> {
    let (Some(map_file), Some(id)) = (&a.map, a.params) else {
        bail!("--capacitance needs --map and --params");
    };
    let map = tracker::selfsense::Map::load(map_file)?;
    if let Some(w) = map.range_warning(&id.params) {
        eprintln!("warning: {w}");
    }
    let stop = stop_on_ctrl_c();
    let end = tracker::live::sense(
        source,
        &map,
        &id.params,
        (format, a.udp),
        &mut std::io::stdin().lock(),
        &mut std::io::stdout().lock(),
        &stop,
    )?;
    eprintln!(
        "live: {} samples, largest latency {:.3} ms; drift {:+.3} % a minute",
        end.samples,
        end.max_latency_ms,
        100.0 * end.drift.per_min
    );
    Ok(Exit::Done)
}

pub(super) fn live_cmd(a: &LiveArgs, quiet: bool) -> Result<Exit> {
    let format = if a.json {
        LineFormat::Json
    } else {
        LineFormat::Csv
    };
    if let Some(source) = a.capacitance {
        return sense_cmd(a, source, format);
    }
    let source = a.frame_source()?;
    if let Some(out) = &a.out {
        tracker::io::check_output_folder(out)?;
    }
    let loaded = a.setup.files(a.source.as_deref()).load()?;
    warn(&loaded.warnings);
    let opts = LiveOptions {
        format,
        udp: a.udp,
        max_residual_mm: a.flagging.max_residual,
    };
    let stop = stop_on_ctrl_c();
    let s = tracker::live::run(
        &source,
        &loaded.setup(),
        &opts,
        &mut std::io::stdout().lock(),
        &stop,
    )?;
    eprintln!("live: {}", s.line());
    let end = s.end(a.out.as_deref())?;
    let c = &end.cycles;
    eprintln!(
        "live: {} cycles, {} ({})",
        c.activations.len(),
        c.class.as_str(),
        c.reason
    );
    if let Some(w) = &end.written {
        log(
            quiet,
            &format!("live: wrote {}.{{parquet,csv}}", w.display()),
        );
    }
    // As analyse: a series whose class is unclear exits 3 (frames of
    // another layout than --pix say so here: most of them flagged).
    if c.class == tracker::protocol::Stability::Unclear {
        return Ok(Exit::Unclear);
    }
    Ok(Exit::Done)
}
