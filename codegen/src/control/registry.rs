//! The one list of control laws. The spec reader, the design, the controller unit, the margins,
//! `check`, `stats` and `armgen simulate` loop over [`LAWS`]; nothing else names every law.

use super::law::{backstepping, ct, hofa, pd, pd_feedforward, ControlLaw};

/// Every law, in output order (the order of the generated modules, tables and plots).
pub static LAWS: [&dyn ControlLaw; 5] =
    [&hofa::Hofa, &ct::Ct, &pd::Pd, &backstepping::Backstepping, &pd_feedforward::PdFeedforward];

/// A handle of a law of [`LAWS`]: compared, ordered and hashed by its position there.
#[derive(Clone, Copy)]
pub struct Kind(usize);

impl Kind {
    /// Every law, in output order.
    pub fn all() -> impl Iterator<Item = Kind> {
        (0..LAWS.len()).map(Kind)
    }

    /// The law whose [`ControlLaw::id`] or one of whose [`ControlLaw::aliases`] is `name`
    /// (case-insensitive).
    pub fn of(name: &str) -> Option<Kind> {
        let name = name.trim().to_ascii_lowercase();
        Kind::all().find(|k| k.id() == name || k.law().aliases().contains(&name.as_str()))
    }

    /// The handle of `law`.
    pub fn from_law(law: &dyn ControlLaw) -> Kind {
        Kind::all().find(|k| k.id() == law.id()).expect("every law is in the registry")
    }

    /// The law.
    pub fn law(self) -> &'static dyn ControlLaw {
        LAWS[self.0]
    }

    /// Its position in [`LAWS`].
    pub fn index(self) -> usize {
        self.0
    }

    /// Identifier used in generated names (`<name>_<id>_step`, module `<id>`).
    pub fn id(self) -> &'static str {
        self.law().id()
    }

    /// Rust type name of the controller.
    pub fn type_name(self) -> &'static str {
        self.law().type_name()
    }

    /// A label for tables and legends.
    pub fn label(self) -> &'static str {
        self.law().label()
    }

    /// The law's own spec table (named in messages).
    pub fn spec_key(self) -> &'static str {
        self.law().sections()[0]
    }

    /// Every name [`Kind::of`] accepts, for messages.
    pub fn names() -> String {
        Kind::all().map(|k| k.id()).collect::<Vec<_>>().join(", ")
    }
}

impl PartialEq for Kind {
    fn eq(&self, other: &Kind) -> bool {
        self.0 == other.0
    }
}

impl Eq for Kind {}

impl PartialOrd for Kind {
    fn partial_cmp(&self, other: &Kind) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Kind {
    fn cmp(&self, other: &Kind) -> std::cmp::Ordering {
        self.0.cmp(&other.0)
    }
}

impl std::hash::Hash for Kind {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.0.hash(h)
    }
}

impl std::fmt::Debug for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ids, type names, tables and command-line names are unique across the registry, and the
    /// ids are identifiers in C and Rust.
    #[test]
    fn names_are_unique_identifiers() {
        let mut seen = std::collections::BTreeSet::new();
        for k in Kind::all() {
            let l = k.law();
            assert!(l.id().chars().all(|c| c.is_ascii_lowercase() || c == '_'), "{}", l.id());
            for name in std::iter::once(l.id()).chain(l.aliases().iter().copied()) {
                assert!(seen.insert(format!("name {name}")), "{name} named twice");
            }
            assert!(seen.insert(format!("type {}", l.type_name())), "{} twice", l.type_name());
            assert!(seen.insert(format!("label {}", l.label())), "{} twice", l.label());
            for t in l.sections() {
                assert!(seen.insert(format!("table {t}")), "table {t} owned twice");
            }
            assert_eq!(Kind::of(l.id()), Some(k));
            assert_eq!(Kind::from_law(l), k);
        }
        assert_eq!(Kind::of("nope"), None);
    }
}
