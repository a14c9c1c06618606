//! A campaign folder: where its rig file, camera file, stills, runs, logs,
//! compliance runs and protocol are, in the default layout (what `tracker
//! synth` writes: `calibration/`, `runs/`, `voltage/`, `compliance/`) or
//! a lab's plain folder (videos beside `rig.toml`, `camera.yml`,
//! `stills/`, `handheld/`).

use std::path::{Path, PathBuf};

/// A campaign folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CampaignDir {
    root: PathBuf,
}

/// A logger's folder in a campaign: each run's log is `<kind>/<run>.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogKind {
    /// The amplifier's voltages (`voltage/`).
    Voltage,
    /// The rolls' capacitances (`capacitance/`).
    Capacitance,
}

impl LogKind {
    fn folder(self) -> &'static str {
        match self {
            LogKind::Voltage => "voltage",
            LogKind::Capacitance => "capacitance",
        }
    }
}

/// A set-up file a run is measured with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetupFile {
    /// The rig file (`rig.toml`).
    Rig,
    /// The camera file (`camera.yml`).
    Camera,
}

impl SetupFile {
    /// The file's name.
    pub fn name(self) -> &'static str {
        match self {
            SetupFile::Rig => "rig.toml",
            SetupFile::Camera => "camera.yml",
        }
    }
}

/// The folder of the default layout that holds the rig's files.
const CALIBRATION: &str = "calibration";
/// The folder of the default layout that holds the run videos.
const RUNS: &str = "runs";
const PROTOCOL: &str = "protocol.toml";

impl CampaignDir {
    pub fn new(root: impl Into<PathBuf>) -> CampaignDir {
        CampaignDir { root: root.into() }
    }

    /// The campaign of a campaign given as a folder or as its campaign
    /// file (the folder the file is in).
    pub fn of(campaign: &Path) -> CampaignDir {
        if campaign.is_file() {
            return CampaignDir::new(match campaign.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                _ => PathBuf::from("."),
            });
        }
        CampaignDir::new(campaign)
    }

    /// The campaign folder a run video belongs to: the folder above
    /// `runs/` in the default layout, else the video's own folder (a
    /// lab's folder of videos). A run's logs are looked for inside it,
    /// never above it.
    pub fn of_video(video: &Path) -> CampaignDir {
        let folder = match video.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        match (folder.file_name(), folder.parent()) {
            (Some(n), Some(up)) if n == RUNS => CampaignDir::new(if up.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                up.to_path_buf()
            }),
            _ => CampaignDir::new(folder),
        }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The campaign file: `campaign.toml`.
    pub fn campaign_file(&self) -> PathBuf {
        self.root.join("campaign.toml")
    }

    /// The folder of run videos: `runs/`.
    pub fn runs(&self) -> PathBuf {
        self.root.join(RUNS)
    }

    /// Whether the folder has the default layout (a `runs/` folder).
    pub fn is_default_layout(&self) -> bool {
        self.runs().is_dir()
    }

    /// A run's video in the default layout: `runs/<name>.<ext>`.
    pub fn run_video(&self, name: &str, ext: &str) -> PathBuf {
        self.runs().join(format!("{name}.{ext}"))
    }

    /// A run's log in the default layout: `<kind>/<name>.csv`.
    pub fn log(&self, kind: LogKind, name: &str) -> PathBuf {
        self.root.join(kind.folder()).join(format!("{name}.csv"))
    }

    /// The log of a run video (by the video's stem, else by `run`, the
    /// run's name), when one is there. Any entry of that name counts, a
    /// link to nothing or a FIFO as well: reading it then says what is
    /// wrong with it, rather than the run going on as if the lab had left
    /// no log.
    pub fn log_of(&self, kind: LogKind, video: &Path, run: Option<&str>) -> Option<PathBuf> {
        let stem = video.file_stem().map(|s| s.to_string_lossy().into_owned());
        stem.into_iter()
            .chain(run.map(str::to_string))
            .map(|n| self.log(kind, &n))
            .find(|p| crate::io::present(p))
    }

    /// The folder of compliance runs: `compliance/`.
    pub fn compliance(&self) -> PathBuf {
        self.root.join("compliance")
    }

    /// A compliance run's video: `compliance/<name>.<ext>`.
    pub fn compliance_video(&self, name: &str, ext: &str) -> PathBuf {
        self.compliance().join(format!("{name}.{ext}"))
    }

    /// A compliance video's load-cell log: `<stem>_force.csv` beside it.
    pub fn force_log_of(video: &Path) -> PathBuf {
        let stem = video
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        video.with_file_name(format!("{stem}_force.csv"))
    }

    /// A set-up file in the default layout: `calibration/<name>`.
    pub fn setup_file(&self, file: SetupFile) -> PathBuf {
        self.root.join(CALIBRATION).join(file.name())
    }

    /// A set-up file in a lab's plain folder: `<name>`, beside the videos.
    pub fn plain_setup_file(&self, file: SetupFile) -> PathBuf {
        self.root.join(file.name())
    }

    /// Where a set-up file of this campaign may be, in the order looked
    /// in: beside the videos (a lab's folder), then `calibration/`.
    pub fn setup_candidates(&self, file: SetupFile) -> [PathBuf; 2] {
        [self.plain_setup_file(file), self.setup_file(file)]
    }

    /// The rig file: `calibration/rig.toml`.
    pub fn rig(&self) -> PathBuf {
        self.setup_file(SetupFile::Rig)
    }

    /// The camera file: `calibration/camera.yml`.
    pub fn camera(&self) -> PathBuf {
        self.setup_file(SetupFile::Camera)
    }

    /// The rig's stills: `calibration/frames/`.
    pub fn frames(&self) -> PathBuf {
        self.root.join(CALIBRATION).join("frames")
    }

    /// The hand-held set: `calibration/handheld/`.
    pub fn handheld(&self) -> PathBuf {
        self.root.join(CALIBRATION).join("handheld")
    }

    /// The hand-held set's own rig file (its board): `rig.toml` in it.
    pub fn handheld_rig(handheld: &Path) -> PathBuf {
        handheld.join(SetupFile::Rig.name())
    }

    /// A lab's plain folder: its stills (`stills/`) and hand-held set
    /// (`handheld/`) beside the videos.
    pub fn plain_frames(&self) -> PathBuf {
        self.root.join("stills")
    }

    pub fn plain_handheld(&self) -> PathBuf {
        self.root.join("handheld")
    }

    /// A lab's plain folder: its protocol file (`protocol.toml`) beside
    /// the videos.
    pub fn plain_protocol(&self) -> PathBuf {
        self.root.join(PROTOCOL)
    }

    /// The printable boards: `calibration/boards/` (`tracker boards`), or
    /// `boards/` in a lab's plain folder (`tracker init`).
    pub fn boards(&self) -> PathBuf {
        self.root.join(CALIBRATION).join("boards")
    }

    pub fn plain_boards(&self) -> PathBuf {
        self.root.join("boards")
    }

    /// The protocol file: `protocol.toml`, else `calibration/protocol.toml`,
    /// else `runs/protocol.toml`, when one is there.
    pub fn protocol(&self) -> Option<PathBuf> {
        [
            self.root.join(PROTOCOL),
            self.root.join(CALIBRATION).join(PROTOCOL),
            self.runs().join(PROTOCOL),
        ]
        .into_iter()
        .find(|p| p.is_file())
    }

    /// The protocol file of a run video: `protocol.toml` beside it, else
    /// the campaign's `calibration/protocol.toml`.
    pub fn protocol_of(video: &Path) -> Option<PathBuf> {
        let dir = video.parent().unwrap_or(Path::new("."));
        [
            dir.join(PROTOCOL),
            dir.join("..").join(CALIBRATION).join(PROTOCOL),
        ]
        .into_iter()
        .find(|p| p.is_file())
    }

    /// The file the synthetic rig writes its exact truth into:
    /// `truth/<name>`.
    pub fn truth(&self, name: &str) -> PathBuf {
        self.root.join("truth").join(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_video_belongs_to_the_folder_above_runs_else_its_own() {
        let c = CampaignDir::of_video(Path::new("lab/runs/a15c18t135.mp4"));
        assert_eq!(c.root(), Path::new("lab"));
        assert_eq!(
            c.log(LogKind::Voltage, "a15c18t135"),
            Path::new("lab/voltage/a15c18t135.csv")
        );
        let plain = CampaignDir::of_video(Path::new("lab/trial3.mp4"));
        assert_eq!(plain.root(), Path::new("lab"));
        assert_eq!(
            CampaignDir::of_video(Path::new("runs/x.mp4")).root(),
            Path::new(".")
        );
        assert_eq!(
            CampaignDir::of_video(Path::new("x.mp4")).root(),
            Path::new(".")
        );
        assert_eq!(
            CampaignDir::force_log_of(Path::new("lab/compliance/pull.mp4")),
            Path::new("lab/compliance/pull_force.csv")
        );
    }
}
