//! The load cell's force unit, and the check that a log's force is in
//! it: a stiffness a hundred times the model's is a log in grams-force
//! read as newtons far more often than a beam a hundred times stiffer.

use super::Region;

/// A force unit a load cell's software writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceUnit {
    Newton,
    Millinewton,
    Kilonewton,
    GramForce,
    KilogramForce,
    PoundForce,
}

/// Every unit, with its name as `--force-unit` takes it and its size in
/// newtons.
const UNITS: [(ForceUnit, &str, f64); 6] = [
    (ForceUnit::Newton, "N", 1.0),
    (ForceUnit::Millinewton, "mN", 1e-3),
    (ForceUnit::Kilonewton, "kN", 1e3),
    (ForceUnit::GramForce, "gf", 9.80665e-3),
    (ForceUnit::KilogramForce, "kgf", 9.80665),
    (ForceUnit::PoundForce, "lbf", 4.448_221_615_260_5),
];

impl ForceUnit {
    /// One of the unit's names: N, mN, kN, gf, kgf, lbf.
    pub fn parse(s: &str) -> Option<ForceUnit> {
        UNITS.iter().find(|u| u.1 == s).map(|u| u.0)
    }

    pub fn name(self) -> &'static str {
        UNITS.iter().find(|u| u.0 == self).map_or("N", |u| u.1)
    }

    /// One of the unit in newtons.
    pub fn newtons(self) -> f64 {
        UNITS.iter().find(|u| u.0 == self).map_or(1.0, |u| u.2)
    }

    /// The names, for a message: "N, mN, kN, gf, kgf, lbf".
    pub fn names() -> String {
        UNITS.map(|u| u.1).join(", ")
    }
}

/// How far (a factor either way) the measured stiffness may lie from the
/// model's before the force's unit is in doubt: the model is within tens
/// of per cent on the rigs it was fitted to, a unit slip is 100 to 1000
/// times.
pub const MAX_STIFFNESS_RATIO: f64 = 10.0;

/// A measured stiffness past `MAX_STIFFNESS_RATIO` of the model's: the
/// median ratio over the regions, the unit the log was read in, and the
/// unit that would explain the ratio when one does (within a factor of 2).
#[derive(Debug, Clone, PartialEq)]
pub struct Implausible {
    pub ratio: f64,
    pub unit: ForceUnit,
    pub likely: Option<ForceUnit>,
}

impl Implausible {
    fn size(&self) -> String {
        if self.ratio >= 1.0 {
            format!("{:.0} times the model's", self.ratio)
        } else {
            format!("1/{:.0} of the model's", 1.0 / self.ratio)
        }
    }

    /// Why the log is refused (its unit was not stated).
    pub fn refusal(&self) -> String {
        let unit = self.unit.name();
        let why = match self.likely {
            Some(u) => format!(
                "its force column reads as {}, not {unit} (give --force-unit {})",
                u.name(),
                u.name()
            ),
            None => format!("its force column is not in {unit}, or the log is another run's"),
        };
        format!(
            "the measured stiffness is {}, past the factor of {MAX_STIFFNESS_RATIO} a real rig differs from it by: {why}; \
             --force-unit {unit} keeps the log as it is",
            self.size()
        )
    }

    /// The warning when the unit was stated (`--force-unit`).
    pub fn warning(&self) -> String {
        format!(
            "the measured stiffness is {}, with the force in {} as --force-unit says",
            self.size(),
            self.unit.name()
        )
    }
}

/// The regions' stiffness against the model's, read in `unit`: None when
/// within `MAX_STIFFNESS_RATIO` either way, or without a prediction.
pub fn implausible(regions: &[Region], unit: ForceUnit) -> Option<Implausible> {
    let mut ratios: Vec<f64> = regions
        .iter()
        .filter_map(|r| r.predicted_nm_per_deg.map(|p| r.stiffness_nm_per_deg / p))
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    if ratios.is_empty() {
        return None;
    }
    let ratio = crate::kinematics::median(&mut ratios);
    if (1.0 / MAX_STIFFNESS_RATIO..=MAX_STIFFNESS_RATIO).contains(&ratio) {
        return None;
    }
    // Read in `unit`, a log in `u` comes out `unit / u` times too large.
    let likely = UNITS
        .iter()
        .map(|u| (u.0, (ratio * u.2 / unit.newtons()).ln().abs()))
        .filter(|(_, miss)| *miss < 2f64.ln())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(u, _)| u);
    Some(Implausible {
        ratio,
        unit,
        likely,
    })
}
