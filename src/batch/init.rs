//! `tracker init`: a lab's folder made ready to fill: a commented rig file
//! (the default rig, to edit into the lab's own), a protocol file, a
//! campaign file listing the videos already there, a `stills/` folder for
//! the calibration stills, and the printable pages (boards and plate
//! markers). A file that is there is kept, never overwritten.

use crate::error::{Error, Result};
use crate::params::RunId;
use crate::places::{CampaignDir, SetupFile};
use crate::report::boards::{write_boards, Paper};
use crate::rig::Rig;
use std::path::{Path, PathBuf};

/// The default rig, every key explained: what a lab edits into its own.
pub const RIG_TEMPLATE: &str = r#"# tracker rig file: the chessboard plates and the plate markers of your rig.
# Every length in millimetres. Measure your printed pages and plates and
# write what you measured (docs/rig-file.md; the frames: docs/rig.md).

# One [[board]] per chessboard plate. Boards are told apart by their grids:
# each needs its own inner-corner count.
[[board]]
name = "reference"          # any name: used in messages and file names
inner_corners = [8, 5]      # inner corners: columns, rows (at least 3 x 3)
square_mm = 10.0            # one square's side, as printed
role = "reference"          # lies in the motion plane: fixes the metric frame (one board)
plane_offset_mm = 0.0       # the markers' plane lies this far in front of the board

[[board]]
name = "left"
inner_corners = [9, 6]
square_mm = 12.0
role = "calibration"        # helps calibrate the lens only
plane_offset_mm = 0.0

[[board]]
name = "right"
inner_corners = [7, 5]
square_mm = 12.0
role = "calibration"
plane_offset_mm = 0.0

[markers]
beam_length_mm = 110.0      # the beam's free length l_B: at rest the top frame T is at (0, l_B) in P

# The base plate's markers, in the motion-plane frame P (x right, y up,
# origin at the beam's clamp): two round dots and one line.
[markers.base]
dots = [[-15.0, -8.0], [15.0, -8.0]]    # dot centres
dot_diameter_mm = 4.0
line = [[0.0, -26.0], [0.0, -14.0]]     # the line's two ends
line_width_mm = 1.5

# The top plate's markers, in the top plate's frame T.
[markers.top]
dots = [[-15.0, 8.0], [15.0, 8.0]]
dot_diameter_mm = 4.0
line = [[0.0, 14.0], [0.0, 26.0]]
line_width_mm = 1.5

# For `tracker compliance` only: where the rope is tied to the top plate
# (in T), the pulley it runs over (fixed, in P), and the top plate's centre
# of mass (in T), about which the moment is taken.
# [rope]
# attach_mm = [-28.0, 15.0]
# pulley_mm = [-52.0, -60.0]
# centre_of_mass_mm = [0.0, 7.5]
"#;

/// The standard protocol, every key explained.
pub const PROTOCOL_TEMPLATE: &str = r#"# tracker protocol file: the actuation protocol's timing (docs/cycles.md).
on_s = 2.0          # seconds each roll is on per activation
off_s = 4.0         # seconds both rolls are off between activations
# first = "right"   # the side of the first activation in the videos, when always the same
voltage_v = 3000    # for the record
"#;

/// What `init` did: the files and folders it wrote and those it kept.
#[derive(Debug, Default)]
pub struct Initialised {
    pub written: Vec<PathBuf>,
    pub kept: Vec<PathBuf>,
    /// The videos listed in the campaign file, and how many of them
    /// name their design.
    pub videos: usize,
    pub named: usize,
    /// A campaign file that was there already: what it still lacks.
    pub missing: Option<Missing>,
}

/// What a lab's campaign file still lacks: its runs with no design
/// (`params = ""`), and the folder's videos it does not list.
#[derive(Debug, Default)]
pub struct Missing {
    pub without_params: Vec<String>,
    pub unlisted: Vec<String>,
}

/// Makes `dir` (created if missing) ready to fill.
pub fn init(dir: &Path, paper: Paper) -> Result<Initialised> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut done = Initialised::default();
    let folder = CampaignDir::new(dir);
    let mut file = |path: PathBuf, text: &str| -> Result<()> {
        if path.exists() {
            done.kept.push(path);
        } else {
            crate::io::write_bytes(&path, text.as_bytes())?;
            done.written.push(path);
        }
        Ok(())
    };
    file(folder.plain_setup_file(SetupFile::Rig), RIG_TEMPLATE)?;
    file(folder.plain_protocol(), PROTOCOL_TEMPLATE)?;
    let (campaign, videos, named) = campaign_text(dir)?;
    file(folder.campaign_file(), &campaign)?;
    done.videos = videos;
    done.named = named;
    if done.kept.contains(&folder.campaign_file()) {
        done.missing = Some(missing(dir)?);
    }
    let boards = folder.plain_boards();
    for path in [folder.plain_frames(), boards.clone()] {
        if path.exists() {
            done.kept.push(path);
            continue;
        }
        if path == boards {
            let rig = Rig::parse(RIG_TEMPLATE, Path::new(SetupFile::Rig.name()))?;
            let staged = crate::io::StagedDir::new(&path)?;
            write_boards(&rig, staged.path(), paper)?;
            staged.commit()?;
        } else {
            std::fs::create_dir_all(&path).map_err(|e| Error::io(&path, e))?;
        }
        done.written.push(path);
    }
    Ok(done)
}

/// The campaign file for the videos in `dir`: one `[[run]]` each, its
/// design from its name when the name says it, else left to fill in.
fn campaign_text(dir: &Path) -> Result<(String, usize, usize)> {
    let videos = super::videos_in(dir)?;
    let mut s = String::from(
        "# tracker campaign file: the runs of this folder (docs/guide/batch.md).\n\
         # Paths are relative to this file. Each [[run]]: its video, its design\n\
         # (params = \"a<a mm>c<c mm>t<t_B in 1/100 mm>\", e.g. a15c18t135 for a = 15 mm,\n\
         # c = 18 mm, t_B = 1.35 mm; empty: not known, no model join), optionally\n\
         # voltage = \"voltage/<name>.csv\", trial = N (else counted per design), name =\n\
         # \"...\" (else the video's stem); any other key (date, operator, prototype,\n\
         # temperature_C, notes) is metadata, carried into every campaign table.\n\n\
         rig = \"rig.toml\"\nstills = \"stills\"\n",
    );
    let mut named = 0;
    for v in &videos {
        let file = v
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let params = match RunId::from_file_name(v) {
            Some(id) => {
                named += 1;
                id.params.name()
            }
            None => String::new(),
        };
        // Values written by the toml crate: a name with a quote, a
        // backslash or a control character stays one valid string.
        let (file, params) = (toml_string(&file), toml_string(&params));
        s += &format!("\n[[run]]\nvideo = {file}\nparams = {params}\n# date = 2026-01-31\n");
    }
    if videos.is_empty() {
        s += "\n# No videos here yet. For each run, a table like:\n# [[run]]\n# video = \"trial1.mp4\"\n# params = \"a15c18t135\"\n# date = 2026-01-31\n";
    }
    Ok((s, videos.len(), named))
}

/// What the folder's campaign file still lacks: the runs it lists with an
/// empty `params`, and the videos of the folder it does not list.
fn missing(dir: &Path) -> Result<Missing> {
    let path = CampaignDir::new(dir).campaign_file();
    let text = crate::io::read_input_text(&path)?;
    let table: toml::Table =
        toml::from_str(&text).map_err(|e| Error::bad_file(&path, format!("not TOML: {e}")))?;
    let runs = table
        .get("run")
        .and_then(|r| r.as_array())
        .map(Vec::as_slice)
        .unwrap_or(&[]);
    let mut m = Missing::default();
    let mut listed = Vec::new();
    for r in runs {
        let Some(video) = r.get("video").and_then(|v| v.as_str()) else {
            continue;
        };
        listed.push(dir.join(video));
        let params = r.get("params").and_then(|p| p.as_str()).unwrap_or("");
        let named = RunId::from_file_name(Path::new(video)).is_some();
        if params.trim().is_empty() && !named {
            m.without_params.push(video.to_string());
        }
    }
    for v in super::videos_in(dir)? {
        if !listed.contains(&v) {
            m.unlisted.push(
                v.file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            );
        }
    }
    Ok(m)
}

/// `text` as a TOML string, quoted and escaped by the toml crate.
fn toml_string(text: &str) -> String {
    toml::Value::String(text.to_string()).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn any_video_name_makes_a_valid_campaign_file() {
        let dir = std::env::temp_dir().join(format!("init-names-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let names = [
            "a\"b.mp4",
            "a\\b.mp4",
            "a\tb.mp4",
            "a\nb.mp4",
            "a'''b.mp4",
            "a15c18t135.mp4",
        ];
        for n in names {
            std::fs::write(dir.join(n), b"").unwrap();
        }
        let (text, videos, named) = campaign_text(&dir).unwrap();
        assert_eq!((videos, named), (names.len(), 1));
        let parsed: toml::Value = toml::from_str(&text).unwrap();
        let mut listed: Vec<String> = parsed["run"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["video"].as_str().unwrap().to_string())
            .collect();
        listed.sort();
        let mut want: Vec<String> = names.iter().map(|n| n.to_string()).collect();
        want.sort();
        assert_eq!(listed, want);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_unit_slip_or_a_dot_on_the_line_is_refused() {
        let good = RIG_TEMPLATE;
        for (from, to, says) in [
            (
                "beam_length_mm = 110.0",
                "beam_length_mm = 1e-9",
                "beam_length_mm",
            ),
            (
                "dot_diameter_mm = 4.0",
                "dot_diameter_mm = 1e-300",
                "dot_diameter_mm",
            ),
            (
                "dots = [[-15.0, -8.0], [15.0, -8.0]]",
                "dots = [[0.0, -20.0], [15.0, -8.0]]",
                "touches the line",
            ),
        ] {
            assert!(good.contains(from), "{from}");
            let text = good.replacen(from, to, 1);
            let e = Rig::parse(&text, Path::new("lab/rig.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("lab/rig.toml") && e.contains(says), "{e}");
        }
        Rig::parse(good, Path::new("lab/rig.toml")).unwrap();
    }

    #[test]
    fn the_templates_are_the_default_rig_and_protocol() {
        let rig = Rig::parse(RIG_TEMPLATE, Path::new("rig.toml")).unwrap();
        assert_eq!(rig, Rig::default());
        let p: crate::protocol::Protocol = {
            let dir = std::env::temp_dir().join(format!("init-protocol-{}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            let f = dir.join("protocol.toml");
            std::fs::write(&f, PROTOCOL_TEMPLATE).unwrap();
            crate::protocol::Protocol::load(&f).unwrap()
        };
        assert_eq!(p, crate::protocol::Protocol::default());
    }
}
