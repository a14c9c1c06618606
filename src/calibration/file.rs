//! The camera file: OpenCV FileStorage YAML (`camera.yml`, loadable by
//! OpenCV itself) and its JSON twin (`camera.json`, for every other tool).

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::io;
use nalgebra::{Vector2, Vector3};
use opencv::core::{FileStorage, FileStorage_Mode, Mat};
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One view (a board in a frame): its reprojection error and its pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewRms {
    pub frame: String,
    pub board: String,
    pub rms_px: f64,
    /// False when the view was dropped as an outlier.
    pub used: bool,
    /// The board's pose in the camera with the final intrinsics: a
    /// rotation vector (rad) and a translation (mm); OpenCV's
    /// extrinsics. Zero in a camera file written without them.
    #[serde(default)]
    pub rvec: [f64; 3],
    #[serde(default)]
    pub tvec: [f64; 3],
}

/// The motion plane: the pose of the marker plane's frame (the reference
/// board's frame moved by its plane offset) in the camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlaneFix {
    pub board: String,
    pub offset_mm: f64,
    pub rvec: [f64; 3],
    pub tvec: [f64; 3],
    /// Reprojection RMS of the reference board's corners.
    pub rms_px: f64,
}

impl PlaneFix {
    pub fn pose(&self) -> Pose {
        Pose::from_rvec(Vector3::from(self.rvec), Vector3::from(self.tvec))
    }

    /// A (distorted) image pixel to the plane's coordinates (mm).
    pub fn image_to_plane(&self, intr: &Intrinsics, px: Vector2<f64>) -> Vector2<f64> {
        self.ideal_to_plane(intr, intr.undistort(intr.to_normalised(px)))
    }

    /// Normalised undistorted image coordinates to the plane (mm).
    pub fn ideal_to_plane(&self, _intr: &Intrinsics, n: Vector2<f64>) -> Vector2<f64> {
        let pose = self.pose();
        // Ray x = s (n, 1) in the camera; plane points X = R p + t, p_z = 0.
        let rt = pose.r.transpose();
        let o = -(rt * pose.t);
        let d = rt * Vector3::new(n.x, n.y, 1.0);
        let s = -o.z / d.z;
        Vector2::new(o.x + s * d.x, o.y + s * d.y)
    }
}

/// The largest stated uncertainty a calibration may have to be measured
/// with: the bending angle to one degree, the plane map to 5 mm (one
/// standard deviation). Past it, `calibrate` refuses to write the file and
/// `analyse` refuses to use one.
pub const MAX_ANGLE_SD_DEG: f64 = 1.0;
pub const MAX_PLANE_SD_MM: f64 = 5.0;

impl Uncertainty {
    /// Why a calibration of this uncertainty cannot be measured with, if
    /// it cannot (a NaN counts as too large).
    pub fn too_large(&self) -> Option<String> {
        let ok = self.angle_deg <= MAX_ANGLE_SD_DEG && self.plane_mm <= MAX_PLANE_SD_MM;
        (!ok).then(|| {
            format!(
                "its stated uncertainty at the robot, bending angle +-{:.3} deg and plane map +-{:.3} mm, \
                 is past what can be measured with (+-{MAX_ANGLE_SD_DEG} deg, +-{MAX_PLANE_SD_MM} mm)",
                self.angle_deg, self.plane_mm
            )
        })
    }
}

/// What the intrinsics' uncertainty means in the motion plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Uncertainty {
    /// Metric error of the plane map (mm, one standard deviation), after the
    /// rigid motion the base markers fix.
    pub plane_mm: f64,
    /// Resulting bending-angle uncertainty (degrees).
    pub angle_deg: f64,
}

/// A lens held fixed (`calibrate --intrinsics`): its intrinsics and,
/// when its calibration stated one, their covariance (as
/// `CameraFile::covariance`).
#[derive(Debug, Clone, PartialEq)]
pub struct FixedLens {
    pub intrinsics: Intrinsics,
    pub covariance: Option<Vec<f64>>,
}

/// A calibration: what `tracker calibrate` writes and the later stages read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraFile {
    pub image_width: u32,
    pub image_height: u32,
    pub intrinsics: Intrinsics,
    pub avg_reprojection_error: f64,
    /// Lens model fitted (reduced, no-k3, full, rational), or fixed.
    pub model: String,
    /// Standard deviations of fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6.
    pub std_devs: Option<Vec<f64>>,
    /// Their covariance, correlations included: 12 x 12, row by row, in
    /// the same order (what a calibration that holds this lens fixed
    /// carries to the plane and the angle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance: Option<Vec<f64>>,
    pub views: Vec<ViewRms>,
    pub board_rms: Vec<(String, f64)>,
    pub plane: Option<PlaneFix>,
    pub uncertainty: Option<Uncertainty>,
    pub rig_file: String,
    pub warnings: Vec<String>,
    pub distinct_poses: usize,
    /// The share of the image's cells (calibration::COVERAGE_GRID squared)
    /// that hold a corner of a used view; NaN when not known.
    #[serde(
        deserialize_with = "crate::io::nan_if_null",
        default = "crate::io::nan"
    )]
    pub coverage: f64,
}

/// A column vector.
fn col(v: &[f64]) -> Result<Mat> {
    let m = Mat::from_slice(v).map_err(cv("matrix"))?;
    m.t().map_err(cv("matrix"))?.to_mat().map_err(cv("matrix"))
}

/// Each view's RMS and, as OpenCV's sample writes them, its extrinsics: a
/// row per view, rvec then tvec.
fn write_views(fs: &mut FileStorage, views: &[ViewRms]) -> Result<()> {
    use opencv::core::write_mat;
    if views.is_empty() {
        return Ok(());
    }
    let w = |r: opencv::Result<()>| r.map_err(cv("writing FileStorage"));
    let rms: Vec<f64> = views.iter().map(|v| v.rms_px).collect();
    w(write_mat(fs, "per_view_reprojection_errors", &col(&rms)?))?;
    let rows: Vec<[f64; 6]> = views
        .iter()
        .map(|v| std::array::from_fn(|j| if j < 3 { v.rvec[j] } else { v.tvec[j - 3] }))
        .collect();
    let m = Mat::from_slice_2d(&rows).map_err(cv("matrix"))?;
    w(write_mat(fs, "extrinsic_parameters", &m))
}

fn cv(ctx: &str) -> impl FnOnce(opencv::Error) -> Error + '_ {
    move |source| Error::OpenCv {
        context: ctx.to_string(),
        source,
    }
}

impl CameraFile {
    /// This file's lens, to hold fixed in another calibration.
    pub fn lens(&self) -> FixedLens {
        FixedLens {
            intrinsics: self.intrinsics,
            covariance: self.covariance.clone(),
        }
    }
}

impl io::Loaded<CameraFile> {
    /// What an output measured with this camera file records of it.
    pub fn reference(&self) -> io::CalibrationRef {
        let u = self.uncertainty.as_ref();
        io::CalibrationRef {
            path: self.origin().stored(),
            hash: self.hash().map(str::to_string),
            model: self.model.clone(),
            rms_px: self.avg_reprojection_error,
            plane_uncertainty_mm: u.map(|u| u.plane_mm).unwrap_or(f64::NAN),
            angle_uncertainty_deg: u.map(|u| u.angle_deg).unwrap_or(f64::NAN),
            warnings: self.warnings.clone(),
        }
    }
}

impl CameraFile {
    /// Number of distortion coefficients to write for the model.
    fn dist_len(&self) -> usize {
        if self.intrinsics.dist[5..].iter().any(|v| *v != 0.0) || self.model == "rational" {
            8
        } else {
            5
        }
    }

    /// The FileStorage YAML text.
    pub fn to_yaml(&self) -> Result<String> {
        let mut fs = FileStorage::new_def(
            ".yml",
            FileStorage_Mode::WRITE as i32 | FileStorage_Mode::MEMORY as i32,
        )
        .map_err(cv("opening FileStorage"))?;
        let i = &self.intrinsics;
        let k = Mat::from_slice_2d(&[[i.fx, 0.0, i.cx], [0.0, i.fy, i.cy], [0.0, 0.0, 1.0]])
            .map_err(cv("matrix"))?;
        let d = Mat::from_slice(&i.dist[..self.dist_len()])
            .map_err(cv("matrix"))?
            .try_clone()
            .map_err(cv("matrix"))?;
        use opencv::core::{write_f64, write_i32, write_mat, write_str};
        let w = |r: opencv::Result<()>| r.map_err(cv("writing FileStorage"));
        // OpenCV's calibration sample's keys first: when, how many views,
        // which calibrateCamera flags (the lens model's; a fixed lens:
        // CALIB_FIX_INTRINSIC).
        w(write_str(&mut fs, "calibration_time", &io::utc_now()))?;
        let used = self.views.iter().filter(|v| v.used).count();
        w(write_i32(&mut fs, "nr_of_frames", used as i32))?;
        let flags = match self.model.parse::<super::LensModel>() {
            Ok(m) => m.flags(),
            Err(_) => opencv::calib3d::CALIB_FIX_INTRINSIC,
        };
        w(write_i32(&mut fs, "flags", flags))?;
        w(write_i32(&mut fs, "image_width", self.image_width as i32))?;
        w(write_i32(&mut fs, "image_height", self.image_height as i32))?;
        w(write_mat(&mut fs, "camera_matrix", &k))?;
        w(write_mat(&mut fs, "distortion_coefficients", &d))?;
        w(write_f64(
            &mut fs,
            "avg_reprojection_error",
            self.avg_reprojection_error,
        ))?;
        w(write_str(&mut fs, "model", &self.model))?;
        if let Some(s) = &self.std_devs {
            w(write_mat(&mut fs, "std_deviations_intrinsics", &col(s)?))?;
        }
        if let Some(c) = &self.covariance {
            let rows: Vec<[f64; 12]> = c
                .chunks(12)
                .map(|r| std::array::from_fn(|j| r[j]))
                .collect();
            let m = Mat::from_slice_2d(&rows).map_err(cv("matrix"))?;
            w(write_mat(&mut fs, "covariance_intrinsics", &m))?;
        }
        write_views(&mut fs, &self.views)?;
        if let Some(p) = &self.plane {
            w(write_str(&mut fs, "reference_board", &p.board))?;
            w(write_f64(&mut fs, "plane_offset_mm", p.offset_mm))?;
            w(write_mat(&mut fs, "plane_rvec", &col(&p.rvec)?))?;
            w(write_mat(&mut fs, "plane_tvec", &col(&p.tvec)?))?;
        }
        if let Some(u) = &self.uncertainty {
            w(write_f64(&mut fs, "plane_uncertainty_mm", u.plane_mm))?;
            w(write_f64(&mut fs, "angle_uncertainty_deg", u.angle_deg))?;
        }
        if self.coverage.is_finite() {
            w(write_f64(&mut fs, "coverage", self.coverage))?;
        }
        w(write_str(&mut fs, "rig_file", &self.rig_file))?;
        fs.release_and_get_string()
            .map_err(cv("closing FileStorage"))
    }

    /// Writes `camera.yml` (or whatever `path` says) and its `.json` twin,
    /// each atomically. The camera file is OpenCV's YAML: a `.json` path
    /// is refused (its twin would overwrite it).
    pub fn write(&self, path: &Path) -> Result<Vec<PathBuf>> {
        if path.extension().map(|e| e == "json").unwrap_or(false) {
            return Err(Error::camera(
                path,
                "the camera file is OpenCV FileStorage YAML (.yml or .yaml); its JSON twin is written beside it",
            ));
        }
        let yaml = self.to_yaml()?;
        io::write_bytes(path, yaml.as_bytes())?;
        let json = path.with_extension("json");
        io::write_json(&json, self)?;
        Ok(vec![path.to_path_buf(), json])
    }

    /// Loads the camera file named: our JSON twin in full, or a FileStorage
    /// YAML (ours or OpenCV's own). See `load_with_notes`.
    pub fn load(path: &Path) -> Result<io::Loaded<CameraFile>> {
        Self::load_with_notes(path).map(|(c, _)| c)
    }

    /// Loads the camera file named, checked (positive focal lengths, finite
    /// values, one image size, no repeated YAML key). A YAML file's JSON
    /// twin beside it adds what the YAML does not hold (views,
    /// uncertainty) when it agrees with the YAML; a twin that is broken or
    /// disagrees is left out, and the notes say so.
    pub fn load_with_notes(path: &Path) -> Result<(io::Loaded<CameraFile>, Vec<String>)> {
        match io::not_a_file(path) {
            None => {}
            Some(io::NotAFile::Missing) => {
                return Err(Error::camera(
                    path,
                    "no such calibration file (`tracker calibrate FRAMES --rig RIG --out FILE` makes one)",
                ))
            }
            Some(why) => return Err(Error::camera(path, why.why())),
        }
        let is_json = path.extension().map(|e| e == "json").unwrap_or(false);
        if is_json {
            let cam = Self::load_json(path)?;
            cam.check().map_err(|m| Error::camera(path, m))?;
            return Ok((cam, Vec::new()));
        }
        let yaml = Self::load_yaml(path)?;
        yaml.check().map_err(|m| Error::camera(path, m))?;
        let twin = path.with_extension("json");
        if !twin.is_file() {
            return Ok((yaml, Vec::new()));
        }
        let note =
            |why: String| format!("{}: {why}; using {} alone", twin.display(), path.display());
        match Self::load_json(&twin) {
            Ok(j) if j.agrees(&yaml) => Ok((yaml.map(|_| j.into_inner()), Vec::new())),
            Ok(_) => Ok((yaml, vec![note("disagrees with the YAML beside it".into())])),
            Err(e) => Ok((yaml, vec![note(format!("unreadable ({e})"))])),
        }
    }

    fn load_json(path: &Path) -> Result<io::Loaded<CameraFile>> {
        io::read_input_text(path)
            .map_err(|e| e.into_kind(Error::camera))?
            .try_map(|text| {
                serde_json::from_str(&text)
                    .map_err(|e| Error::camera(path, format!("not a tracker camera file: {e}")))
            })
    }

    /// Whether two camera files hold the same camera and plane.
    fn agrees(&self, other: &CameraFile) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
        let (a, b) = (&self.intrinsics, &other.intrinsics);
        let plane = match (&self.plane, &other.plane) {
            (Some(p), Some(q)) => p
                .rvec
                .iter()
                .chain(&p.tvec)
                .zip(q.rvec.iter().chain(&q.tvec))
                .all(|(x, y)| close(*x, *y)),
            (None, None) => true,
            _ => false,
        };
        (self.image_width, self.image_height) == (other.image_width, other.image_height)
            && [a.fx, a.fy, a.cx, a.cy]
                .iter()
                .chain(&a.dist)
                .zip([b.fx, b.fy, b.cx, b.cy].iter().chain(&b.dist))
                .all(|(x, y)| close(*x, *y))
            && plane
    }

    /// What a camera file must be to measure with (the bad value named).
    fn check(&self) -> std::result::Result<(), String> {
        let i = &self.intrinsics;
        if self.image_width == 0 || self.image_height == 0 {
            return Err(format!(
                "image size {}x{}: expected a positive width and height",
                self.image_width, self.image_height
            ));
        }
        if (i.width, i.height) != (self.image_width, self.image_height) {
            return Err(format!(
                "the intrinsics are for {}x{} images but image_width/image_height say {}x{}",
                i.width, i.height, self.image_width, self.image_height
            ));
        }
        for (name, v) in [("fx", i.fx), ("fy", i.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "camera_matrix: focal length {name} = {v}; expected a positive number of pixels"
                ));
            }
        }
        for (name, v) in [("cx", i.cx), ("cy", i.cy)] {
            if !v.is_finite() {
                return Err(format!(
                    "camera_matrix: principal point {name} = {v}; expected a finite number"
                ));
            }
        }
        if let Some(k) = i.dist.iter().position(|d| !d.is_finite()) {
            return Err(format!(
                "distortion_coefficients[{k}] = {}; expected a finite number",
                i.dist[k]
            ));
        }
        if let Some(p) = &self.plane {
            if p.rvec.iter().chain(&p.tvec).any(|v| !v.is_finite()) {
                return Err("plane_rvec/plane_tvec: expected finite numbers".into());
            }
            if p.tvec[2] <= 0.0 {
                return Err(format!(
                    "plane_tvec: the motion plane is {} mm from the camera; expected it in front (positive)",
                    p.tvec[2]
                ));
            }
        }
        Ok(())
    }

    fn load_yaml(path: &Path) -> Result<io::Loaded<CameraFile>> {
        let raw = io::read_input_text(path).map_err(|e| e.into_kind(Error::camera))?;
        let cam = Self::parse_yaml(&raw, path)?;
        Ok(raw.map(|_| cam))
    }

    /// A camera file from FileStorage YAML text; `path` names it in
    /// messages.
    fn parse_yaml(raw: &str, path: &Path) -> Result<CameraFile> {
        let bad = |m: &str| Error::camera(path, m.to_string());
        refuse_repeated_keys(raw, path)?;
        let st = Storage::parse(raw, path)?;
        let (mat, int) = (|k: &str| st.mat(k), |k: &str| st.int(k));
        let (real, text) = (|k: &str| st.real(k), |k: &str| st.text(k));
        let k = mat("camera_matrix")?;
        let d = mat("distortion_coefficients")?;
        if k.len() != 9 {
            return Err(bad("camera_matrix: expected a 3x3 matrix"));
        }
        // The intrinsics this tool uses: fx, fy, cx, cy, no skew, [0 0 1].
        if k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
            return Err(bad(
                "camera_matrix: expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew, last row 0 0 1)",
            ));
        }
        let mut dist = [0.0; 8];
        for (o, v) in dist.iter_mut().zip(&d) {
            *o = *v;
        }
        let (w, h) = (int("image_width")?, int("image_height")?);
        // No plane when neither key is there (a lens-only file); either one
        // there must be a readable 3-vector, with the other.
        let plane = if st.node("plane_rvec").is_err() && st.node("plane_tvec").is_err() {
            None
        } else {
            let (r, t) = (mat("plane_rvec")?, mat("plane_tvec")?);
            if r.len() != 3 || t.len() != 3 {
                return Err(bad("plane_rvec, plane_tvec: expected 3x1 matrices"));
            }
            Some(PlaneFix {
                board: text("reference_board").unwrap_or_default(),
                offset_mm: real("plane_offset_mm").unwrap_or(0.0),
                rvec: [r[0], r[1], r[2]],
                tvec: [t[0], t[1], t[2]],
                rms_px: f64::NAN,
            })
        };
        Ok(CameraFile {
            image_width: w,
            image_height: h,
            intrinsics: Intrinsics {
                width: w,
                height: h,
                fx: k[0],
                fy: k[4],
                cx: k[2],
                cy: k[5],
                dist,
            },
            avg_reprojection_error: real("avg_reprojection_error").unwrap_or(f64::NAN),
            model: text("model").unwrap_or_else(|| "unknown".into()),
            std_devs: mat("std_deviations_intrinsics").ok(),
            covariance: mat("covariance_intrinsics").ok().filter(|c| c.len() == 144),
            views: Vec::new(),
            board_rms: Vec::new(),
            plane,
            uncertainty: None,
            rig_file: text("rig_file").unwrap_or_default(),
            warnings: Vec::new(),
            distinct_poses: 0,
            coverage: real("coverage").unwrap_or(f64::NAN),
        })
    }
}

/// FileStorage keeps one of a repeated key silently: refuse them.
fn refuse_repeated_keys(text: &str, path: &Path) -> Result<()> {
    let mut keys = std::collections::BTreeSet::new();
    for line in text.lines() {
        let Some((key, _)) = line.split_once(':') else {
            continue;
        };
        let top = !line.starts_with([' ', '\t', '-', '%', '#']);
        if top && !key.is_empty() && !keys.insert(key.trim().to_string()) {
            return Err(Error::camera(
                path,
                format!("key '{}' appears twice", key.trim()),
            ));
        }
    }
    Ok(())
}

/// An OpenCV FileStorage open for reading, its values by key; a missing or
/// mistyped key is named with the file.
struct Storage<'a> {
    fs: FileStorage,
    path: &'a Path,
}

impl<'a> Storage<'a> {
    /// The storage of `text`, the contents of `path` (read once, by the
    /// caller).
    fn parse(text: &str, path: &'a Path) -> Result<Storage<'a>> {
        let not = || Error::camera(path, "not an OpenCV FileStorage (YAML/XML) file");
        let mode = FileStorage_Mode::READ as i32 | FileStorage_Mode::MEMORY as i32;
        let fs = FileStorage::new_def(text, mode).map_err(|_| not())?;
        if !fs.is_opened().unwrap_or(false) {
            return Err(not());
        }
        Ok(Storage { fs, path })
    }

    fn bad(&self, m: String) -> Error {
        Error::camera(self.path, m)
    }

    fn node(&self, key: &str) -> Result<opencv::core::FileNode> {
        match self.fs.get(key) {
            Ok(n) if !n.empty().unwrap_or(true) => Ok(n),
            _ => Err(self.bad(format!("missing key '{key}'"))),
        }
    }

    fn mat(&self, key: &str) -> Result<Vec<f64>> {
        let m = self
            .node(key)?
            .mat()
            .map_err(|_| self.bad(format!("key '{key}' is not a matrix")))?;
        super::views::mat_to_vec(&m)
    }

    /// A whole number of pixels, 1 to 100000: FileStorage reads a word as
    /// the largest integer and keeps a negative one.
    fn int(&self, key: &str) -> Result<u32> {
        let n = self.node(key)?;
        let v = match n.is_int() {
            Ok(true) => n.to_i32().ok(),
            _ => None,
        };
        match v {
            Some(v) if (1..=100_000).contains(&v) => Ok(v as u32),
            _ => Err(self.bad(format!(
                "key '{key}': expected a whole number of pixels from 1 to 100000"
            ))),
        }
    }

    fn real(&self, key: &str) -> Option<f64> {
        self.node(key).ok().and_then(|n| n.to_f64().ok())
    }

    fn text(&self, key: &str) -> Option<String> {
        self.node(key).ok().and_then(|n| n.to_string().ok())
    }
}
