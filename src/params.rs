//! Run parameters (a, c, t_B) and their names such as `a15c18t135`.

use crate::error::{Error, Result};
use std::fmt;

/// The design parameters of one run, in millimetres.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunParams {
    /// Horizontal distance of the lower RDEA pivots from the beam.
    pub a_mm: f64,
    /// Horizontal distance of the upper RDEA pivots from the beam.
    pub c_mm: f64,
    /// Beam thickness t_B.
    pub t_mm: f64,
}

const FORM: &str = "expected the form a<a_mm>c<c_mm>t<t_B in 1/100 mm>, e.g. a15c18t135 \
                    (a = 15 mm, c = 18 mm, t_B = 1.35 mm)";

impl RunParams {
    /// Parses a run name such as `a15c18t135`.
    pub fn parse(name: &str) -> Result<Self> {
        let bad = || {
            Error::invalid(
                format!("run parameters '{name}'"),
                format!("do not parse: {FORM}"),
            )
        };
        let rest = name.strip_prefix('a').ok_or_else(bad)?;
        let (a, rest) = rest.split_once('c').ok_or_else(bad)?;
        let (c, t) = rest.split_once('t').ok_or_else(bad)?;
        let num = |s: &str| -> Result<u32> {
            if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) || s.len() > 4 {
                return Err(bad());
            }
            s.parse().map_err(|_| bad())
        };
        let (a, c, t) = (num(a)?, num(c)?, num(t)?);
        if a == 0 || c == 0 || t == 0 {
            return Err(Error::invalid(
                format!("run parameters '{name}'"),
                format!("a, c and t_B must be positive; {FORM}"),
            ));
        }
        Ok(RunParams {
            a_mm: a as f64,
            c_mm: c as f64,
            t_mm: t as f64 / 100.0,
        })
    }

    /// The run's canonical name.
    pub fn name(&self) -> String {
        format!(
            "a{}c{}t{}",
            self.a_mm.round() as i64,
            self.c_mm.round() as i64,
            (self.t_mm * 100.0).round() as i64
        )
    }

    /// The 32 designs of a campaign (docs/rig.md): c in {18, 21, 24, 30},
    /// a in {15, 18}, t_B in {1.35, 1.40, 1.45, 1.50}.
    pub fn campaign() -> Vec<RunParams> {
        let mut v = Vec::new();
        for t in [1.35, 1.40, 1.45, 1.50] {
            for a in [15.0, 18.0] {
                for c in [18.0, 21.0, 24.0, 30.0] {
                    v.push(RunParams {
                        a_mm: a,
                        c_mm: c,
                        t_mm: t,
                    });
                }
            }
        }
        v
    }
}

/// The designs the model's calibrated preset was fitted over, a little
/// widened (docs/model.md): a from 12 to 20 mm, c from 15 to 32 mm, t_B
/// from 1.25 to 1.60 mm. Outside it the model extrapolates.
pub const MODEL_RANGE: [(&str, f64, f64); 3] =
    [("a", 12.0, 20.0), ("c", 15.0, 32.0), ("t_B", 1.25, 1.60)];

impl RunParams {
    /// A warning when the design lies outside `MODEL_RANGE`, naming the
    /// value and the range (a name such as `a15c18t1375` reads t_B as
    /// 13.75 mm).
    pub fn range_warning(&self) -> Option<String> {
        let values = [self.a_mm, self.c_mm, self.t_mm];
        let out: Vec<String> = MODEL_RANGE
            .iter()
            .zip(values)
            .filter(|((_, lo, hi), v)| !(*lo..=*hi).contains(v))
            .map(|((name, lo, hi), v)| format!("{name} = {v} mm is outside {lo} to {hi} mm"))
            .collect();
        (!out.is_empty()).then(|| {
            format!(
                "design {}: {}, the range the model was calibrated over; its prediction is an extrapolation (the name gives t_B in hundredths of a millimetre: t135 is 1.35 mm)",
                self.name(),
                out.join(", ")
            )
        })
    }
}

/// One run of a campaign: its design and which trial of it (1 for the
/// first). Files name repeated trials `a15c18t135_2` or `a15c18t135-r2`;
/// the run's name is `a15c18t135` for the first trial and `a15c18t135-r2`
/// for the others.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunId {
    pub params: RunParams,
    pub trial: u32,
}

impl RunId {
    /// Parses `a15c18t135`, `a15c18t135_2` or `a15c18t135-r2`.
    pub fn parse(name: &str) -> Result<RunId> {
        let (design, trial) = match name.rsplit_once('_').or_else(|| name.rsplit_once("-r")) {
            Some((d, k)) if !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()) => {
                let trial: u32 = k.parse().map_err(|_| {
                    Error::invalid(
                        format!("run '{name}'"),
                        format!("trial '{k}' is not a number"),
                    )
                })?;
                if trial == 0 {
                    return Err(Error::invalid(
                        format!("run '{name}'"),
                        "trials are numbered from 1",
                    ));
                }
                (d, trial)
            }
            _ => (name, 1),
        };
        Ok(RunId {
            params: RunParams::parse(design)?,
            trial,
        })
    }

    /// Finds a run in a file name such as `runs/a15c18t135-r2.mp4`.
    pub fn from_file_name(path: &std::path::Path) -> Option<RunId> {
        Self::parse(path.file_stem()?.to_str()?).ok()
    }

    /// The run's name: the design's, with `-r<trial>` after the first trial.
    pub fn name(&self) -> String {
        match self.trial {
            1 => self.params.name(),
            k => format!("{}-r{k}", self.params.name()),
        }
    }
}

impl fmt::Display for RunParams {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl std::str::FromStr for RunParams {
    type Err = Error;

    fn from_str(s: &str) -> Result<RunParams> {
        RunParams::parse(s)
    }
}

impl std::str::FromStr for RunId {
    type Err = Error;

    fn from_str(s: &str) -> Result<RunId> {
        RunId::parse(s)
    }
}

/// Whether `name` can name a run's results folder of its own: not empty,
/// not hidden (nor `.` or `..`), no path separator.
pub fn names_a_folder(name: &str) -> bool {
    !(name.is_empty() || name.starts_with('.') || name.contains(['/', '\\']))
}

/// A run's name from its video's (or frame folder's) stem: the folder its
/// results go into. A stem that cannot name a folder of its own (empty,
/// `.`, `..`, hidden) is refused: the run's folder would replace whatever
/// has that name.
pub fn run_name(video: &std::path::Path) -> Result<String> {
    let stem = video
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    if !names_a_folder(&stem) {
        return Err(Error::bad_file(
            video,
            format!("the name '{stem}' cannot name the run's results folder: rename the video"),
        ));
    }
    Ok(stem)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_names() {
        let p = RunParams::parse("a15c18t135").unwrap();
        assert_eq!((p.a_mm, p.c_mm, p.t_mm), (15.0, 18.0, 1.35));
        assert_eq!(p.name(), "a15c18t135");
        assert_eq!(RunParams::parse("a18c30t150").unwrap().name(), "a18c30t150");
    }

    #[test]
    fn trials_are_named_one_way() {
        for (file, name, trial) in [
            ("a15c18t135", "a15c18t135", 1),
            ("a15c18t135_2", "a15c18t135-r2", 2),
            ("a15c18t135-r3", "a15c18t135-r3", 3),
        ] {
            let id = RunId::parse(file).unwrap();
            assert_eq!((id.name().as_str(), id.trial), (name, trial));
            assert_eq!(id.params.name(), "a15c18t135");
        }
        assert!(RunId::parse("a15c18t135_0").is_err());
        assert!(RunId::parse("a15c18t135_x").is_err());
    }

    #[test]
    fn a_design_outside_the_model_range_is_named() {
        assert!(RunParams::parse("a15c18t135")
            .unwrap()
            .range_warning()
            .is_none());
        let w = RunParams::parse("a15c18t1375")
            .unwrap()
            .range_warning()
            .unwrap();
        assert!(
            w.contains("t_B = 13.75 mm") && w.contains("1.25 to 1.6"),
            "{w}"
        );
    }

    #[test]
    fn rejects_malformed() {
        for bad in [
            "",
            "a15c18",
            "15c18t135",
            "a15c18t",
            "ax5c18t135",
            "a15c18t1.35",
            "a0c18t135",
        ] {
            let e = RunParams::parse(bad).unwrap_err().to_string();
            assert!(e.contains("a15c18t135"), "{bad}: {e}");
        }
    }

    #[test]
    fn campaign_has_32_distinct_runs() {
        let mut names: Vec<_> = RunParams::campaign().iter().map(|p| p.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 32);
    }
}
