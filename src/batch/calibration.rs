//! A campaign's camera: given, ready in the campaign, or calibrated once
//! from its stills (and hand-held set) into the results folder and reused
//! while its frames and rig are unchanged.

use super::manifest::{content_manifest, manifest_matches};
use super::Layout;
use crate::error::{Error, Result};
use crate::io::{Loaded, Opened};
use crate::places::{CampaignDir, ResultsDir};
use crate::rig::Rig;
use std::path::{Path, PathBuf};

/// The campaign's camera file: `given`, the layout's ready camera file,
/// or calibrated now from the layout's stills (with the lens from its
/// hand-held set when there is one) into `<out>/calibration/camera.yml`
/// with its residuals figure; calibrated again only when the frames or the
/// rig change; one process at a time (the shards of a batch wait for the
/// first). Returns the file and whether it was calibrated now.
pub fn campaign_calibration(
    lay: &Layout,
    given: Option<&Path>,
    out: &Path,
    rig: &Loaded<Rig>,
) -> Result<(PathBuf, bool)> {
    use crate::calibration::{Options, Refine};
    use crate::pipeline::{self, CalibrationJob};
    if let Some(c) = given.map(Path::to_path_buf).or(lay.calibration.clone()) {
        return Ok((c, false));
    }
    let frames = &lay.frames;
    if !frames.is_dir() {
        return Err(Error::bad_file(
            frames,
            "no calibration: give --calib, or provide calibration/camera.yml or calibration frames here",
        ));
    }
    let results = ResultsDir::new(out);
    let camera_file = results.camera();
    // Shards side by side: the first calibrates, the others wait and
    // find it done.
    let _lock = crate::io::Turn::wait(&results.calibration())?;
    let hand = &lay.handheld;
    let mut stills = crate::source::image_files(frames)?;
    if hand.is_dir() {
        stills.extend(crate::source::image_files(hand).unwrap_or_default());
    }
    let stills: Vec<Opened> = stills.iter().map(|p| Opened::file(p)).collect();
    let mut inputs: Vec<&Loaded<()>> = stills.iter().collect();
    let rig_input = rig.same_origin(());
    inputs.push(&rig_input);
    let m = content_manifest(&inputs)?;
    let mpath = results.calibration_manifest();
    if camera_file.is_file() && manifest_matches(&mpath, &m) {
        return Ok((camera_file, false));
    }
    let _ = std::fs::remove_file(&mpath);
    let hand_rig = CampaignDir::handheld_rig(hand);
    let fixed = if hand.is_dir() && hand_rig.is_file() {
        let hrig = Rig::load(&hand_rig)?;
        let lens = pipeline::calibrate(
            hand,
            &hrig,
            &CalibrationJob::default(),
            &results.lens(),
            &|_, _| {},
        )?;
        let lens_file = results.lens().display().to_string();
        Some(Loaded::made(lens.cam.lens(), &lens_file))
    } else {
        None
    };
    let job = CalibrationJob {
        options: Options {
            fixed,
            ..Default::default()
        },
        refine: Refine::default(),
        every: 1,
        // The batch's own calibration follows the campaign's frames.
        replace_plane: true,
    };
    pipeline::calibrate(frames, rig, &job, &camera_file, &|_, _| {})?;
    crate::io::write_json(&mpath, &m)?;
    Ok((camera_file, true))
}
