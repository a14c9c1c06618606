//! `tracker calibrate` (and a batch's calibration): the boards found, the
//! camera calibrated, the camera file and its residuals figure written.

use crate::calibration::{self, CameraFile};
use crate::error::{Error, Result};
use crate::io::Loaded;
use crate::rig::Rig;
use std::path::{Path, PathBuf};

/// How to calibrate: the fit's options (with the fixed lens and the file it
/// came from), the corner refinement, which frames of a video (every
/// `every`-th).
#[derive(Debug, Clone, Default)]
pub struct CalibrationJob {
    pub options: calibration::Options,
    pub refine: calibration::Refine,
    pub every: usize,
    /// Whether a camera file with the motion plane may be replaced by one
    /// without (`--force`).
    pub replace_plane: bool,
}

/// A finished calibration: the camera, the boards it came from, and the
/// files written.
pub struct Calibrated {
    pub cam: CameraFile,
    pub det: calibration::Detections,
    pub written: Vec<PathBuf>,
}

/// `tracker calibrate` (and a batch's calibration): finds the boards of `rig` in `input`, calibrates,
/// and writes the camera file `out` (YAML and its JSON twin) and
/// `<out>_residuals.{png,svg,pdf}` beside it, all staged and put in place
/// together (a full disk leaves the old files as they were). Fixed
/// intrinsics must be for the frames' size. A camera file with the motion
/// plane is replaced by one without only with `replace_plane`.
pub fn calibrate(
    input: &Path,
    rig: &Loaded<Rig>,
    job: &CalibrationJob,
    out: &Path,
    progress: &dyn Fn(u64, u64),
) -> Result<Calibrated> {
    let det = calibration::detect(input, rig, job.every, &job.refine, progress)?;
    check_fixed_size(job, input, &det)?;
    let cam = calibration::calibrate(&det, rig, &job.options)?;
    if cam.plane.is_none() && !job.replace_plane {
        keep_the_plane(out)?;
    }
    let file_name = out
        .file_name()
        .ok_or_else(|| Error::bad_file(out, "not a file's name"))?;
    let folder = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let held = crate::io::FolderLock::shared(folder)?;
    let staged = crate::io::StagedFiles::new(&held, &stem)?;
    cam.write(&staged.path().join(file_name))?;
    let fig = staged.path().join(format!("{stem}_residuals"));
    residual_figure(&cam, &det, rig, &fig)?;
    staged.commit()?;
    let fig = out.with_file_name(format!("{stem}_residuals"));
    let mut written = vec![out.to_path_buf(), out.with_extension("json")];
    written.extend(["png", "svg", "pdf"].map(|e| fig.with_extension(e)));
    Ok(Calibrated { cam, det, written })
}

/// Refuses a fixed lens (`--intrinsics`) made for another frame size.
fn check_fixed_size(
    job: &CalibrationJob,
    input: &Path,
    det: &calibration::Detections,
) -> Result<()> {
    if let Some(lens) = &job.options.fixed {
        let f = &lens.intrinsics;
        if (f.width, f.height) != (det.width, det.height) {
            return Err(Error::camera(
                lens.path(),
                format!(
                    "intrinsics are for {}x{} frames but {} has {}x{}",
                    f.width,
                    f.height,
                    input.display(),
                    det.width,
                    det.height
                ),
            ));
        }
    }
    Ok(())
}

/// The residuals figure: every corner's residual, the covered cells and
/// the three worst views, into `fig` (.png, .svg, .pdf).
fn residual_figure(
    cam: &calibration::CameraFile,
    det: &calibration::Detections,
    rig: &Rig,
    fig: &Path,
) -> Result<()> {
    let res = calibration::residuals(cam, det, rig)?;
    let boards: Vec<String> = rig.boards.iter().map(|b| b.name.clone()).collect();
    let mut views: Vec<&calibration::ViewRms> = cam.views.iter().filter(|v| v.used).collect();
    views.sort_by(|a, b| b.rms_px.total_cmp(&a.rms_px));
    let worst: Vec<String> = views
        .iter()
        .take(3)
        .map(|v| {
            // The file's name: the figure is the width of a page.
            let file = Path::new(&v.frame)
                .file_name()
                .map_or(v.frame.clone(), |n| n.to_string_lossy().into_owned());
            format!("{file} board '{}': {:.3} px", v.board, v.rms_px)
        })
        .collect();
    let cells = calibration::covered_cells(
        res.iter().map(|r| (r.1.x, r.1.y)),
        cam.image_width,
        cam.image_height,
    );
    crate::report::write_figure(
        fig,
        &crate::report::Residuals {
            corners: &res,
            boards: &boards,
            size: (cam.image_width, cam.image_height),
            rms: cam.avg_reprojection_error,
            cells: &cells,
            coverage: cam.coverage,
            worst: &worst,
        },
    )?;
    Ok(())
}

/// Refuses to replace a camera file that has the motion plane with this
/// one, which has none.
fn keep_the_plane(out: &Path) -> Result<()> {
    let has_plane = out.is_file()
        && CameraFile::load(out)
            .map(|c| c.plane.is_some())
            .unwrap_or(false);
    if !has_plane {
        return Ok(());
    }
    Err(Error::bad_file(
        out,
        "has the motion plane and this calibration has none (no reference board in view: a lens-only calibration); it is kept: write to another --out (lens.yml), or give --force to replace it",
    ))
}
