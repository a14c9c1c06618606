//! A results folder (`analyse --out`, `batch --out`) and one run's
//! results in it: the names of the files a run, a batch's calibration and
//! its merge write, which every later command reads back.

use std::path::PathBuf;

/// A results folder: a folder per run, the batch's calibration, the
/// compliance runs and the merged campaign.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResultsDir {
    root: PathBuf,
}

impl ResultsDir {
    pub fn new(root: impl Into<PathBuf>) -> ResultsDir {
        ResultsDir { root: root.into() }
    }

    /// A run's folder: `<run>/`.
    pub fn run(&self, name: &str) -> RunDir {
        RunDir::new(self.root.join(name))
    }

    /// The folder of the batch's own calibration: `calibration/`.
    pub fn calibration(&self) -> PathBuf {
        self.root.join("calibration")
    }

    /// The batch's camera file: `calibration/camera.yml`.
    pub fn camera(&self) -> PathBuf {
        self.calibration().join("camera.yml")
    }

    /// Its residuals figure (`calibration/camera_residuals.png`).
    pub fn camera_residuals_png(&self) -> PathBuf {
        self.calibration().join("camera_residuals.png")
    }

    /// The lens calibrated from the hand-held set: `calibration/lens.yml`.
    pub fn lens(&self) -> PathBuf {
        self.calibration().join("lens.yml")
    }

    /// What the batch's calibration was made from:
    /// `calibration/manifest.json`.
    pub fn calibration_manifest(&self) -> PathBuf {
        self.calibration().join("manifest.json")
    }

    /// What the merged campaign was made from: `manifest.json`.
    pub fn manifest(&self) -> PathBuf {
        self.root.join("manifest.json")
    }

    /// The compliance runs' folders: `compliance/`.
    pub fn compliance(&self) -> PathBuf {
        self.root.join("compliance")
    }

    /// A compliance run's figure: `compliance/<run>/compliance.png`.
    pub fn compliance_png(&self, run: &str) -> PathBuf {
        self.compliance().join(run).join("compliance.png")
    }
}

/// One run's results (a run's folder, or the staged folder that becomes
/// it): its track, summary and manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir {
    dir: PathBuf,
}

impl RunDir {
    /// The file that names the video a run was measured from.
    pub const TRACK: &'static str = "track.json";
    /// The file a batch writes last into a run's folder.
    pub const MANIFEST: &'static str = "manifest.json";

    pub fn new(dir: impl Into<PathBuf>) -> RunDir {
        RunDir { dir: dir.into() }
    }

    /// The run's summary: `summary.json`.
    pub fn summary(&self) -> PathBuf {
        self.dir.join("summary.json")
    }

    /// The run's track: `track.json`.
    pub fn track(&self) -> PathBuf {
        self.dir.join(Self::TRACK)
    }

    /// What the run was made from (a batch's): `manifest.json`.
    pub fn manifest(&self) -> PathBuf {
        self.dir.join(Self::MANIFEST)
    }
}
