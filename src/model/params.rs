//! The model's parameters (docs/model.md, "Parameters"), presets, and overrides by
//! name or from a TOML file.

use crate::error::{Error, Result};
use crate::io::Loaded;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::str::FromStr;

/// Every parameter of the quasi-static model, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct ModelParams {
    /// Top plate mass (kg).
    pub m_TP: f64,
    /// Gravity (m/s^2).
    pub g: f64,
    /// Lower pivots above the clamp, h_L = b (m).
    pub b: f64,
    /// Upper pivots above the tip, h_U = b_top (m).
    pub b_top: f64,
    /// Top plate's centre of mass above the tip (m); docs/model.md: b_top / 2.
    pub h_cm: f64,
    /// Passive length between the pivots (m).
    pub l_cr: f64,
    /// Beam length (m).
    pub l_B: f64,
    /// Beam width, towards the camera (m).
    pub w_B: f64,
    /// Beam Young's modulus (Pa).
    pub E_B: f64,
    /// Roll dimensions unstretched (m): length, width, film thickness.
    pub L1: f64,
    pub L2: f64,
    pub L3: f64,
    /// Yeoh coefficients (Pa).
    pub C10: f64,
    pub C20: f64,
    pub C30: f64,
    pub alpha_e1: f64,
    pub eta_b: f64,
    pub eps_r: f64,
    pub eps0: f64,
    /// Rolled dielectric layers.
    pub n: f64,
    /// RDEA force scale.
    pub kappa: f64,
    /// Actuation voltage (V).
    pub v_max: f64,
    /// Voltage step of the quasi-static sweep (V).
    pub v_step: f64,
    /// Beam segments.
    pub segments: usize,
}

/// The most dielectric layers a roll is taken to have (a rolled actuator
/// has a few to tens; more is a typing error).
const N_MAX: f64 = 1000.0;

/// The named parameter sets of docs/model.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// kappa = 1.1615: reproduces the paper's 24.0 degrees at (18, 15, 1.35).
    Calibrated,
    /// kappa = 1: the appendix's values as printed.
    Literal,
}

impl Preset {
    pub fn as_str(&self) -> &'static str {
        match self {
            Preset::Calibrated => "calibrated",
            Preset::Literal => "literal",
        }
    }
}

impl FromStr for Preset {
    type Err = Error;

    fn from_str(s: &str) -> Result<Preset> {
        match s {
            "calibrated" => Ok(Preset::Calibrated),
            "literal" => Ok(Preset::Literal),
            _ => Err(Error::invalid(
                format!("model preset '{s}'"),
                "expected calibrated or literal",
            )),
        }
    }
}

/// Declares `Param`, one variant per field of `ModelParams`, with its name
/// and the field's get and set: a declarative table, one row a parameter.
macro_rules! params {
    ($($variant:ident => $field:ident),* $(,)?) => {
        /// A model parameter, by the name docs/model.md gives it.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Param {
            $($variant),*
        }

        impl Param {
            /// Every parameter, in the order of `ModelParams`' fields.
            pub const ALL: &'static [Param] = &[$(Param::$variant),*];

            /// The parameter's name, as the model file and `fitted.toml` write it.
            pub fn name(self) -> &'static str {
                match self {
                    $(Param::$variant => stringify!($field)),*
                }
            }
        }

        impl ModelParams {
            /// A parameter's value (a count as a number).
            pub fn get(&self, p: Param) -> f64 {
                match p {
                    $(Param::$variant => self.$field as f64),*
                }
            }

            fn put(&mut self, p: Param, v: f64) {
                match p {
                    $(Param::$variant => self.$field = v as _),*
                }
            }
        }
    };
}

params! {
    MTp => m_TP, G => g, B => b, BTop => b_top, HCm => h_cm, LCr => l_cr,
    LB => l_B, WB => w_B, EB => E_B, L1 => L1, L2 => L2, L3 => L3,
    C10 => C10, C20 => C20, C30 => C30, AlphaE1 => alpha_e1, EtaB => eta_b,
    EpsR => eps_r, Eps0 => eps0, N => n, Kappa => kappa, VMax => v_max,
    VStep => v_step, Segments => segments,
}

impl Param {
    /// Whether the parameter counts something (a whole number of at least 1).
    pub fn is_count(self) -> Option<&'static str> {
        match self {
            Param::N => Some("dielectric layers"),
            Param::Segments => Some("beam segments"),
            _ => None,
        }
    }

    /// Every parameter's name, comma-separated (for messages).
    pub fn names() -> String {
        Param::ALL
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl FromStr for Param {
    type Err = Error;

    fn from_str(s: &str) -> Result<Param> {
        let s = s.trim();
        Param::ALL
            .iter()
            .copied()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                Error::invalid(
                    s,
                    format!(
                        "no such model parameter; the parameters are {}",
                        Param::names()
                    ),
                )
            })
    }
}

/// A parameter given a value: `NAME=VALUE`, e.g. `E_B=1.7e9`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Assignment {
    pub param: Param,
    pub value: f64,
}

impl FromStr for Assignment {
    type Err = Error;

    fn from_str(s: &str) -> Result<Assignment> {
        let (name, value) = s.split_once('=').ok_or_else(|| {
            Error::invalid(format!("'{s}'"), "expected NAME=VALUE, e.g. E_B=1.7e9")
        })?;
        let param: Param = name.parse()?;
        let value = value.trim();
        let v: f64 = value
            .parse()
            .map_err(|_| Error::invalid(param.name(), format!("'{value}' is not a number")))?;
        Ok(Assignment { param, value: v })
    }
}

impl ModelParams {
    /// A preset's parameters.
    pub fn preset(p: Preset) -> ModelParams {
        ModelParams {
            m_TP: 0.012,
            g: 9.81,
            b: 0.015,
            b_top: 0.015,
            h_cm: 0.0075,
            l_cr: 0.0138,
            l_B: 0.110,
            w_B: 0.010,
            E_B: 1.9e9,
            L1: 0.0682,
            L2: 0.078,
            L3: 47.6e-6,
            C10: 218_000.0,
            C20: -24_000.0,
            C30: 16_000.0,
            alpha_e1: 0.74,
            eta_b: 0.74,
            eps_r: 2.8,
            eps0: 8.85e-12,
            n: 2.0,
            kappa: match p {
                Preset::Calibrated => 1.1615,
                Preset::Literal => 1.0,
            },
            v_max: 3000.0,
            v_step: 50.0,
            segments: 40,
        }
    }

    /// Sets one parameter, then checks the whole set: a value that is not
    /// finite, a count that is not whole, or a set that is not physical is
    /// refused (and `self` left as it was).
    pub fn set(&mut self, a: Assignment) -> Result<()> {
        let (name, v) = (a.param.name(), a.value);
        if !v.is_finite() {
            return Err(Error::invalid(
                name,
                format!("'{v}' is not a finite number"),
            ));
        }
        if let Some(counts) = a.param.is_count() {
            if v.fract() != 0.0 || v < 1.0 {
                return Err(Error::invalid(
                    name,
                    format!("'{v}' is not a whole number of at least 1 ({name} counts {counts})"),
                ));
            }
        }
        let mut q = *self;
        q.put(a.param, v);
        q.validate()
            .map_err(|why| Error::invalid("the model's parameters", why))?;
        *self = q;
        Ok(())
    }

    /// The parameters of a preset, then a TOML file's, then the
    /// overrides, in that order.
    ///
    /// The result's origin is the file when one is given, else the preset.
    pub fn compose(
        preset: Preset,
        file: Option<&Path>,
        sets: &[Assignment],
    ) -> Result<Loaded<ModelParams>> {
        let mut p = ModelParams::preset(preset);
        let from = file.map(|f| p.apply_file(f)).transpose()?;
        for s in sets {
            p.set(*s)?;
        }
        Ok(match from {
            Some(file) => file.map(|_| p),
            None => Loaded::made(p, &format!("the {} preset", preset.as_str())),
        })
    }

    /// Every parameter as `name = value` lines under a comment header: a
    /// file `--model-file` reads back whatever the preset.
    pub fn to_toml(&self, header: &str) -> String {
        let mut text: String = header.lines().map(|l| format!("# {l}\n")).collect();
        let values = serde_json::to_value(self).expect("serialises");
        for p in Param::ALL {
            text += &format!("{} = {}\n", p.name(), values[p.name()]);
        }
        text
    }

    /// Overrides parameters from a TOML file of `name = value` lines; the
    /// file as it was read.
    pub fn apply_file(&mut self, path: &Path) -> Result<Loaded<()>> {
        let text = crate::io::read_input_text(path).map_err(|e| e.into_kind(Error::model_file))?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| {
            Error::model_file(path, format!("not a TOML table of name = value: {e}"))
        })?;
        for (k, v) in table {
            let value = match v {
                toml::Value::Float(f) => f,
                toml::Value::Integer(i) => i as f64,
                other => {
                    return Err(Error::model_file(
                        path,
                        format!("key '{k}': expected a number, got {other}"),
                    ))
                }
            };
            let param: Param = k
                .parse()
                .map_err(|e: Error| Error::model_file(path, e.to_string()))?;
            self.set(Assignment { param, value })
                .map_err(|e| Error::model_file(path, e.to_string()))?;
        }
        Ok(text.map(|_| ()))
    }

    /// Rejects non-physical values.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let positive = [
            ("m_TP", self.m_TP),
            ("l_B", self.l_B),
            ("w_B", self.w_B),
            ("E_B", self.E_B),
            ("L1", self.L1),
            ("L2", self.L2),
            ("L3", self.L3),
            ("eps_r", self.eps_r),
            ("eps0", self.eps0),
            ("n", self.n),
            ("kappa", self.kappa),
            ("v_step", self.v_step),
            ("v_max", self.v_max),
        ];
        for (name, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!(
                    "model parameter {name} = {v}: expected a positive number"
                ));
            }
        }
        for (name, v) in [
            ("g", self.g),
            ("b", self.b),
            ("b_top", self.b_top),
            ("h_cm", self.h_cm),
            ("l_cr", self.l_cr),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!(
                    "model parameter {name} = {v}: expected a non-negative number"
                ));
            }
        }
        // Each voltage step solves the beam's equilibrium (about 0.1 ms per
        // step and design here): more than 10000 steps per sweep would take
        // minutes per design, and an absurd v_max would exhaust memory.
        let steps = self.v_max / self.v_step;
        if steps > 10_000.0 {
            return Err(format!(
                "model parameters v_max = {} and v_step = {}: the sweep would take {steps:.0} steps; at most 10000 (raise v_step or lower v_max)",
                self.v_max, self.v_step
            ));
        }
        if self.v_max < self.v_step {
            return Err(format!(
                "model parameters v_max = {} and v_step = {}: the sweep needs at least one step (v_max at least v_step)",
                self.v_max, self.v_step
            ));
        }
        if self.n.fract() != 0.0 || self.n > N_MAX {
            return Err(format!(
                "model parameter n = {}: expected a whole number of dielectric layers, 1 to {N_MAX}",
                self.n
            ));
        }
        if self.segments < 4 || self.segments > 400 {
            return Err(format!(
                "model parameter segments = {}: expected 4 to 400",
                self.segments
            ));
        }
        Ok(())
    }
}
