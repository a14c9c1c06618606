//! The rig file (`calibration/rig.toml`): the chessboard plates and the
//! plate markers that the camera sees, as docs/rig.md describes them. Every stage
//! reads the rig from here; nothing assumes the defaults.

use crate::error::{Error, Result};
use crate::io::Loaded;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a board is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BoardRole {
    /// Lies in the motion plane: fixes the metric frame.
    Reference,
    /// Used only for the intrinsics.
    Calibration,
}

/// One chessboard plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Board {
    pub name: String,
    /// Inner corners: columns, rows.
    pub inner_corners: [u32; 2],
    pub square_mm: f64,
    pub role: BoardRole,
    /// The marker plane's distance in front of this board, towards the camera.
    #[serde(default)]
    pub plane_offset_mm: f64,
}

/// The markers of one plate: two dots and one line, in the plate's frame (mm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateMarkers {
    pub dots: [[f64; 2]; 2],
    pub dot_diameter_mm: f64,
    pub line: [[f64; 2]; 2],
    pub line_width_mm: f64,
}

/// The base plate's markers (in P) and the top plate's (in T).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Markers {
    /// Beam length l_B: at rest T's origin is at (0, l_B) in P.
    #[serde(default = "default_beam")]
    pub beam_length_mm: f64,
    pub base: PlateMarkers,
    pub top: PlateMarkers,
}

fn default_beam() -> f64 {
    110.0
}

/// The compliance experiment's rope (docs/guide/compliance.md): it pulls
/// the top plate from a point on it towards a fixed pulley, and a load
/// cell measures its force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rope {
    /// Where the rope is tied to the top plate, in T (mm).
    pub attach_mm: [f64; 2],
    /// The pulley the rope runs over, fixed, in P (mm).
    pub pulley_mm: [f64; 2],
    /// The top plate's centre of mass, in T (mm): the moment is taken
    /// about it.
    pub centre_of_mass_mm: [f64; 2],
}

impl Default for Rope {
    /// The synthetic rig's rope: tied at the top plate's left edge at the
    /// upper pivots' height, running down beside the left roll; the centre
    /// of mass half a plate height above the beam's tip (docs/model.md).
    fn default() -> Rope {
        Rope {
            attach_mm: [-28.0, 15.0],
            pulley_mm: [-52.0, -60.0],
            centre_of_mass_mm: [0.0, 7.5],
        }
    }
}

/// A whole rig file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rig {
    #[serde(rename = "board")]
    pub boards: Vec<Board>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub markers: Option<Markers>,
    /// The compliance rope, for `tracker compliance`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rope: Option<Rope>,
}

impl Default for Rig {
    /// The synthetic rig's defaults (docs/rig.md).
    fn default() -> Self {
        let plate = |sign: f64| PlateMarkers {
            dots: [[-15.0, sign * 8.0], [15.0, sign * 8.0]],
            dot_diameter_mm: 4.0,
            line: [[0.0, sign * 26.0], [0.0, sign * 14.0]],
            line_width_mm: 1.5,
        };
        let mut top = plate(1.0);
        top.line = [[0.0, 14.0], [0.0, 26.0]];
        Rig {
            boards: vec![
                Board {
                    name: "reference".into(),
                    inner_corners: [8, 5],
                    square_mm: 10.0,
                    role: BoardRole::Reference,
                    plane_offset_mm: 0.0,
                },
                Board {
                    name: "left".into(),
                    inner_corners: [9, 6],
                    square_mm: 12.0,
                    role: BoardRole::Calibration,
                    plane_offset_mm: 0.0,
                },
                Board {
                    name: "right".into(),
                    inner_corners: [7, 5],
                    square_mm: 12.0,
                    role: BoardRole::Calibration,
                    plane_offset_mm: 0.0,
                },
            ],
            markers: Some(Markers {
                beam_length_mm: default_beam(),
                base: plate(-1.0),
                top,
            }),
            rope: None,
        }
    }
}

/// The lengths of the rig file's arrays: two inner-corner counts per
/// board, two dots of two coordinates and a line of two points per plate.
fn array_lengths(raw: &toml::Table) -> std::result::Result<(), String> {
    let len = |v: Option<&toml::Value>| v.and_then(|v| v.as_array()).map(|a| a.len());
    if let Some(boards) = raw.get("board").and_then(|b| b.as_array()) {
        for (i, b) in boards.iter().enumerate() {
            if let Some(n) = len(b.get("inner_corners")).filter(|n| *n != 2) {
                return Err(format!(
                    "board[{i}].inner_corners: {n} numbers; expected two (columns, rows)"
                ));
            }
        }
    }
    let markers = raw.get("markers");
    for plate in ["base", "top"] {
        let m = markers.and_then(|m| m.get(plate));
        for (key, what) in [("dots", "two dots"), ("line", "a line's two ends")] {
            let Some(points) = m.and_then(|m| m.get(key)).and_then(|v| v.as_array()) else {
                continue;
            };
            if points.len() != 2 || points.iter().any(|p| len(Some(p)) != Some(2)) {
                return Err(format!(
                    "markers.{plate}.{key}: expected {what}, each [x, y] in mm"
                ));
            }
        }
    }
    Ok(())
}

impl Rig {
    /// Reads and validates a rig file.
    pub fn load(path: &Path) -> Result<Loaded<Rig>> {
        if !path.is_file() {
            return Err(Error::rig(
                path,
                "no such rig file (docs/rig-file.md says what it holds; `tracker synth` writes the synthetic rig's)",
            ));
        }
        crate::io::read_input_text(path)
            .map_err(|e| e.into_kind(Error::rig))?
            .try_map(|text| Self::parse(&text, path))
    }

    /// Parses and validates rig-file text; `path` names it in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Rig> {
        let rig: Rig = toml::from_str(text)
            .map_err(|e| Error::rig(path, format!("not a valid rig file: {e}")))?;
        // serde reads a fixed-size array from a longer list: check lengths.
        let raw: toml::Table = toml::from_str(text)
            .map_err(|e| Error::rig(path, format!("not a valid rig file: {e}")))?;
        array_lengths(&raw).map_err(|msg| Error::rig(path, msg))?;
        rig.validate().map_err(|msg| Error::rig(path, msg))?;
        Ok(rig)
    }

    /// The rig file's text.
    pub fn to_toml(&self) -> String {
        let mut s = String::from(
            "# tracker rig file: chessboard plates and plate markers (docs/rig-file.md says what it holds).\n\
             # Lengths in mm. Base markers in the motion-plane frame P, top markers in the\n\
             # top plate's frame T.\n\n",
        );
        s.push_str(&toml::to_string(self).expect("a rig always serialises"));
        s
    }

    fn validate(&self) -> std::result::Result<(), String> {
        if self.boards.is_empty() {
            return Err("key 'board': expected at least one [[board]] table".into());
        }
        for (i, b) in self.boards.iter().enumerate() {
            let at = format!("board[{i}] ('{}')", b.name);
            if let Some(j) = self.boards[..i].iter().position(|o| o.name == b.name) {
                return Err(format!(
                    "{at}.name: board[{j}] has the same name; each board needs its own"
                ));
            }
            if b.inner_corners[0] < 3 || b.inner_corners[1] < 3 {
                return Err(format!(
                    "{at}.inner_corners = {:?}: expected at least 3 x 3 inner corners",
                    b.inner_corners
                ));
            }
            length(&format!("{at}.square_mm"), b.square_mm, true)?;
            length(&format!("{at}.plane_offset_mm"), b.plane_offset_mm, false)?;
            if b.inner_corners[0] > 200 || b.inner_corners[1] > 200 {
                return Err(format!(
                    "{at}.inner_corners = {:?}: expected at most 200 x 200 inner corners",
                    b.inner_corners
                ));
            }
            for (j, o) in self.boards.iter().enumerate().take(i) {
                let same = |g: [u32; 2], h: [u32; 2]| g == h || g == [h[1], h[0]];
                if same(b.inner_corners, o.inner_corners) {
                    return Err(format!(
                        "{at}.inner_corners = {:?} is the grid of board[{j}] ('{}'): boards are told \
                         apart by their grids, so each needs its own",
                        b.inner_corners, o.name
                    ));
                }
            }
        }
        if self
            .boards
            .iter()
            .filter(|b| b.role == BoardRole::Reference)
            .count()
            > 1
        {
            return Err(
                "key 'board.role': expected at most one board with role = \"reference\"".into(),
            );
        }
        if let Some(r) = &self.rope {
            r.validate()?;
        }
        match &self.markers {
            Some(m) => m.validate(),
            None => Ok(()),
        }
    }

    /// A rig of these boards alone (no plate markers, no rope).
    pub fn boards_only(boards: Vec<Board>) -> Rig {
        Rig {
            boards,
            markers: None,
            rope: None,
        }
    }

    /// The reference board, if the rig has one.
    pub fn reference(&self) -> Option<&Board> {
        self.boards.iter().find(|b| b.role == BoardRole::Reference)
    }
}

impl Loaded<Rig> {
    /// The markers, or an error saying that this stage needs them.
    pub fn markers(&self) -> Result<&Markers> {
        self.markers.as_ref().ok_or_else(|| {
            Error::rig(
                self.path(),
                "this rig file has no [markers] tables; tracking needs them",
            )
        })
    }
}

impl Markers {
    /// Checks the markers' sizes: positive, lines longer than wide, dots
    /// apart.
    fn validate(&self) -> std::result::Result<(), String> {
        let m = self;
        length("markers.beam_length_mm", m.beam_length_mm, true)?;
        for (name, p) in [("base", &m.base), ("top", &m.top)] {
            length(
                &format!("markers.{name}.dot_diameter_mm"),
                p.dot_diameter_mm,
                true,
            )?;
            length(
                &format!("markers.{name}.line_width_mm"),
                p.line_width_mm,
                true,
            )?;
            for (i, xy) in p.dots.iter().chain(&p.line).enumerate() {
                let what = if i < 2 { "dots" } else { "line" };
                for v in xy {
                    length(&format!("markers.{name}.{what}"), *v, false)?;
                }
            }
            let len = ((p.line[1][0] - p.line[0][0]).powi(2)
                + (p.line[1][1] - p.line[0][1]).powi(2))
            .sqrt();
            if len <= 2.0 * p.line_width_mm {
                return Err(format!(
                    "markers.{name}.line: expected a line longer than twice its width (length {len:.2} mm)"
                ));
            }
            let sep = ((p.dots[1][0] - p.dots[0][0]).powi(2)
                + (p.dots[1][1] - p.dots[0][1]).powi(2))
            .sqrt();
            if sep <= p.dot_diameter_mm {
                return Err(format!("markers.{name}.dots: the two dots overlap"));
            }
            // A dot touching the line would be one blob with it.
            let clear = p.dot_diameter_mm / 2.0 + p.line_width_mm / 2.0;
            for (k, d) in p.dots.iter().enumerate() {
                let gap = to_segment(*d, p.line[0], p.line[1]);
                if gap <= clear {
                    return Err(format!(
                        "markers.{name}.dots: dot {} at ({}, {}) touches the line ({gap:.2} mm from its axis; a dot and the line need {clear:.2} mm to be told apart)",
                        k + 1,
                        d[0],
                        d[1]
                    ));
                }
            }
        }
        Ok(())
    }
}

impl Rope {
    fn validate(&self) -> std::result::Result<(), String> {
        for (name, xy) in [
            ("rope.attach_mm", self.attach_mm),
            ("rope.pulley_mm", self.pulley_mm),
            ("rope.centre_of_mass_mm", self.centre_of_mass_mm),
        ] {
            for v in xy {
                length(name, v, false)?;
            }
        }
        Ok(())
    }
}

/// The largest length or coordinate a rig file may give (mm): 10 m.
pub const RIG_MAX_MM: f64 = 10_000.0;

/// The smallest length a rig file may give (mm): 10 µm, below anything
/// printed or measured on a rig (a value under it is a unit slip).
pub const RIG_MIN_MM: f64 = 0.01;

/// A length or coordinate of the rig file: finite, at most `RIG_MAX_MM`
/// across, and at least `RIG_MIN_MM` when `positive`.
fn length(name: &str, v: f64, positive: bool) -> std::result::Result<(), String> {
    let ok = v.is_finite() && v.abs() <= RIG_MAX_MM && (!positive || v >= RIG_MIN_MM);
    if ok {
        return Ok(());
    }
    let what = if positive {
        format!("a length from {RIG_MIN_MM} to {RIG_MAX_MM}")
    } else {
        format!("a coordinate at most {RIG_MAX_MM} across")
    };
    Err(format!("{name} = {v}: expected {what} (mm)"))
}

/// The distance from point `p` to the segment from `a` to `b`.
fn to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips() {
        let rig = Rig::default();
        let back = Rig::parse(&rig.to_toml(), Path::new("rig.toml")).unwrap();
        assert_eq!(rig, back);
    }

    #[test]
    fn boards_only_is_valid() {
        let text = "[[board]]\nname = \"hand\"\ninner_corners = [9, 6]\nsquare_mm = 30.0\nrole = \"calibration\"\n";
        let dir = std::env::temp_dir().join(format!("tracker-rig-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("h.toml");
        std::fs::write(&path, text).unwrap();
        let rig = Rig::load(&path).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert!(rig.markers.is_none());
        assert!(rig.reference().is_none());
        assert!(rig.markers().unwrap_err().to_string().contains("h.toml"));
    }

    #[test]
    fn errors_name_file_and_key() {
        let cases = [
            ("[[board]]\nname = \"x\"\ninner_corners = [9, 6]\nrole = \"calibration\"\n", "square_mm"),
            ("[[board]]\nname = \"x\"\ninner_corners = [2, 6]\nsquare_mm = 1.0\nrole = \"calibration\"\n", "inner_corners"),
            ("[[board]]\nname = \"x\"\ninner_corners = [9, 6]\nsquare_mm = -1.0\nrole = \"calibration\"\n", "square_mm"),
            ("[[board]]\nname = \"x\"\ninner_corners = [9, 6]\nsquare_mm = \"a\"\nrole = \"calibration\"\n", "square_mm"),
            ("[[board]]\nname = \"x\"\ninner_corners = [9, 6]\nsquare_mm = 1e-300\nrole = \"calibration\"\n", "square_mm"),
            (
                "[[board]]\nname = \"x\"\ninner_corners = [9, 6]\nsquare_mm = 1.0\nrole = \"calibration\"\n\
                 [[board]]\nname = \"y\"\ninner_corners = [6, 9]\nsquare_mm = 1.0\nrole = \"calibration\"\n",
                "grid",
            ),
        ];
        for (text, key) in cases {
            let e = Rig::parse(text, Path::new("bad/rig.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("bad/rig.toml") && e.contains(key), "{e}");
        }
    }
}
