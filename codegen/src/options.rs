//! The generation options as data: [`Options`], one field per [`Config`] setter, whose field
//! names are the keys of a bundle manifest entry ([`crate::bundle`]) and, with `-` for `_`, the
//! options of `armgen generate`. This struct is the one place those names are defined: the
//! manifest reads an entry straight into it, the list of valid keys in an error comes from it
//! ([`Options::keys`]), and a test of the command line checks that every `armgen generate`
//! option is one of them.

use crate::back::Precision;
use crate::error::{Error, Result};
use crate::generate::{Config, Lang};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Every option of one generation that a [`Config`] setter takes, all optional (absent: the
/// `Config` default). Paths are relative to the folder given to [`Options::apply`] (for a bundle
/// manifest, the workspace root: the manifest folder's parent).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Options {
    /// Module name, C identifier prefix and file stem ([`Config::name`], `--name`).
    pub name: Option<String>,
    /// Output languages, `"c"` and/or `"rust"` ([`Config::langs`], `--lang`).
    pub lang: Option<Vec<String>>,
    /// `"f64"` or `"f32"` ([`Config::precision`], `--precision`); a bundle entry may give a
    /// list, one variant each (f32 written as `<name>_f32.*`).
    pub precision: Option<Precisions>,
    /// Gravity in m/s², root-link coordinates ([`Config::gravity`], `--gravity`).
    pub gravity: Option<[f64; 3]>,
    /// Function groups or single functions ([`Config::functions`], `--functions`).
    pub functions: Option<Vec<String>>,
    /// Links that get task-space functions ([`Config::frames`], `--frames`).
    pub frames: Option<Vec<String>>,
    /// A controller spec ([`Config::controller`], `--controller`).
    pub controller: Option<PathBuf>,
    /// `true`: the controllers of the default spec derived from the robot
    /// ([`Config::default_controller`]; `armgen generate` without `--controller` when no
    /// `<robot stem>.control.toml` exists).
    pub default_controller: Option<bool>,
    /// Base parameters as a run-time argument ([`Config::runtime_params`], `--runtime-params`).
    pub runtime_params: Option<bool>,
    /// Path of the runtime crate in the generated Rust ([`Config::runtime_path`]).
    pub runtime_path: Option<String>,
    /// Every angle and axis as written, no snapping ([`Config::exact`], `--exact`).
    pub exact: Option<bool>,
    /// Refuse robots with more actuated joints ([`Config::max_dof`], `--max-dof`).
    pub max_dof: Option<usize>,
    /// A drive file: joint armature and friction ([`Config::drive`], `--drive`).
    pub drive: Option<PathBuf>,
    /// `"strict"`, `"balance"` or `"accept"`: what to do with link inertias that violate the
    /// triangle inequality ([`Config::inertia`], `--inertia`; absent: negligible violations
    /// balanced, others refused).
    pub inertia: Option<String>,
}

/// The `precision` option: one precision, or (in a bundle entry) a list of variants.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Precisions {
    /// `precision = "f32"`.
    One(PrecisionName),
    /// `precision = ["f64", "f32"]`.
    Many(Vec<PrecisionName>),
}

/// A precision as written in a manifest.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PrecisionName {
    /// `"f64"`.
    F64,
    /// `"f32"`.
    F32,
}

impl PrecisionName {
    /// The precision of the emitted code.
    pub fn precision(self) -> Precision {
        match self {
            PrecisionName::F64 => Precision::F64,
            PrecisionName::F32 => Precision::F32,
        }
    }
}

impl Precisions {
    /// The listed precisions, in order.
    pub fn list(&self) -> Vec<PrecisionName> {
        match self {
            Precisions::One(p) => vec![*p],
            Precisions::Many(v) => v.clone(),
        }
    }
}

impl Options {
    /// The option names (the keys a manifest entry may hold), in declaration order: read from
    /// the struct itself, so they cannot drift from what is accepted.
    pub fn keys() -> &'static [&'static str] {
        let mut fields: &'static [&'static str] = &[];
        let _ = Options::deserialize(FieldNames(&mut fields));
        fields
    }

    /// Sets every given option on `config`; relative paths are taken relative to `base`. An
    /// error for an unknown language, a precision list (one `Config` has one precision) or both
    /// `controller` and `default_controller`.
    pub fn apply(&self, config: &mut Config, base: &Path) -> Result<()> {
        if let Some(n) = &self.name {
            config.name(n);
        }
        if let Some(langs) = &self.lang {
            let langs: Vec<Lang> = langs.iter().map(|l| l.parse()).collect::<Result<_>>()?;
            config.langs(&langs);
        }
        if let Some(p) = &self.precision {
            match p.list()[..] {
                [one] => {
                    config.precision(one.precision());
                }
                _ => {
                    return Err(Error::Option {
                        option: "precision".into(),
                        problem: format!("{p:?} is not one precision"),
                        fix: "give \"f64\" or \"f32\" (a list of variants is for bundle manifests)".into(),
                    })
                }
            }
        }
        if let Some(g) = self.gravity {
            config.gravity(g);
        }
        if let Some(f) = &self.functions {
            config.functions(f);
        }
        if let Some(f) = &self.frames {
            config.frames(f);
        }
        match (&self.controller, self.default_controller) {
            (Some(_), Some(true)) => {
                return Err(Error::Option {
                    option: "controller".into(),
                    problem: "both a controller spec and default_controller = true are given".into(),
                    fix: "keep one of `controller` and `default_controller`".into(),
                })
            }
            (Some(spec), _) => {
                config.controller(base.join(spec));
            }
            (None, Some(true)) => {
                config.default_controller();
            }
            (None, _) => {}
        }
        if let Some(on) = self.runtime_params {
            config.runtime_params(on);
        }
        if let Some(p) = &self.runtime_path {
            config.runtime_path(p);
        }
        if let Some(on) = self.exact {
            config.exact(on);
        }
        if let Some(n) = self.max_dof {
            config.max_dof(n);
        }
        if let Some(d) = &self.drive {
            config.drive(base.join(d));
        }
        if let Some(p) = &self.inertia {
            config.inertia(p.parse()?);
        }
        Ok(())
    }
}

/// A deserializer that only records the field names a struct asks for (then fails).
struct FieldNames<'a>(&'a mut &'static [&'static str]);

impl<'de> serde::Deserializer<'de> for FieldNames<'_> {
    type Error = serde::de::value::Error;

    fn deserialize_any<V: serde::de::Visitor<'de>>(self, _: V) -> std::result::Result<V::Value, Self::Error> {
        Err(serde::de::Error::custom("field names only"))
    }

    fn deserialize_struct<V: serde::de::Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _visitor: V,
    ) -> std::result::Result<V::Value, Self::Error> {
        *self.0 = fields;
        Err(serde::de::Error::custom("field names only"))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option
        unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_the_fields_and_each_is_accepted() {
        let keys = Options::keys();
        assert!(keys.len() >= 13, "{keys:?}");
        for k in ["name", "lang", "precision", "gravity", "functions", "frames", "controller", "exact", "drive"] {
            assert!(keys.contains(&k), "{k} missing from {keys:?}");
        }
        // One value per key, and every key changes what is read.
        let text = r#"
            name = "arm"
            lang = ["c"]
            precision = "f32"
            gravity = [0.0, 0.0, -9.8]
            functions = ["gravity"]
            frames = ["tool"]
            controller = "arm.control.toml"
            default_controller = false
            runtime_params = true
            runtime_path = "crate::rt"
            exact = true
            max_dof = 12
            drive = "arm.drive.toml"
            inertia = "balance"
        "#;
        let table: toml::Table = toml::from_str(text).unwrap();
        assert_eq!(table.len(), keys.len(), "the sample sets every key once");
        for k in table.keys() {
            assert!(keys.contains(&k.as_str()), "{k}");
        }
        let o: Options = toml::from_str(text).unwrap();
        assert_ne!(o, Options::default());
        let one = Options {
            precision: Some(Precisions::Many(vec![PrecisionName::F64, PrecisionName::F32])),
            ..Default::default()
        };
        let err = one.apply(&mut Config::new("x.urdf"), Path::new(".")).unwrap_err().to_string();
        assert!(err.contains("precision") && err.contains("fix:"), "{err}");
        let bad = Options { inertia: Some("loose".into()), ..Default::default() };
        let err = bad.apply(&mut Config::new("x.urdf"), Path::new(".")).unwrap_err().to_string();
        assert!(err.contains("loose") && err.contains("strict, balance or accept"), "{err}");
        let unknown = toml::from_str::<Options>("colour = 1").unwrap_err().to_string();
        assert!(unknown.contains("colour"), "{unknown}");
    }
}
