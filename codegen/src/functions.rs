//! Function groups: the one place that names what a generated unit can hold.
//!
//! A unit holds only the functions its user asked for ([`crate::Config::functions`],
//! `armgen generate --functions`, `functions = [...]` in a bundle manifest entry), and only
//! those are traced: a group that was not asked for costs no generation time, no code and no
//! flash. The groups, in the order a unit prints them:
//!
//! | group | functions |
//! |---|---|
//! | `dynamics` (default) | `mass_matrix`, `coriolis_matrix`, `gravity`, `inverse_dynamics`, `nonlinear_effects`, `forward_dynamics`, `friction` |
//! | `fused` | `mass_coriolis_gravity` (M, C and G in one pass) |
//! | `regressor` | `regressor`, `base_regressor`, the parameter tables (`NPARAMS`, `NBASE`, `params`, `base_params`, `base_map`) and the CLI's `<name>_params.json` |
//! | `task` | per frame `<frame>_pose`, `<frame>_jacobian`, `<frame>_jdot_qd`, and the frame tables (`--frames` implies it) |
//! | `derivatives` | `inverse_dynamics_derivatives`, `forward_dynamics_derivatives` |
//!
//! `all` is every group. Single functions are named as above; for the task group `pose`,
//! `jacobian` and `jdot_qd` select that function of every frame. Whatever the selection, a
//! unit keeps its identity: `DOF`, the joint names, gravity in its banner, and a header line
//! saying which functions it holds.

use crate::error::{Error, Result};
use std::collections::BTreeSet;

/// A group of generated functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Group {
    /// M, C, G, ID, FD, C q̇ + G + τ_f and the drive train's friction.
    Dynamics,
    /// The fused M, C, G.
    Fused,
    /// The regressor, the base regressor and the parameter tables.
    Regressor,
    /// Frame poses, Jacobians and J̇ q̇.
    Task,
    /// ∂ID and ∂FD.
    Derivatives,
}

impl Group {
    /// Every group, in the order a unit prints them.
    pub const ALL: [Group; 5] = [Group::Dynamics, Group::Fused, Group::Regressor, Group::Task, Group::Derivatives];

    /// The name users write (`--functions dynamics`).
    pub fn id(self) -> &'static str {
        match self {
            Group::Dynamics => "dynamics",
            Group::Fused => "fused",
            Group::Regressor => "regressor",
            Group::Task => "task",
            Group::Derivatives => "derivatives",
        }
    }

    /// The functions of the group, in the order they are printed (for [`Group::Task`], the kinds
    /// of per-frame function: `<frame>_pose`, …).
    pub fn functions(self) -> &'static [&'static str] {
        match self {
            Group::Dynamics => &[
                "mass_matrix",
                "coriolis_matrix",
                "gravity",
                "inverse_dynamics",
                "nonlinear_effects",
                "forward_dynamics",
                "friction",
            ],
            Group::Fused => &["mass_coriolis_gravity"],
            Group::Regressor => &["regressor", "base_regressor"],
            Group::Task => &TASK_KINDS,
            Group::Derivatives => &["inverse_dynamics_derivatives", "forward_dynamics_derivatives"],
        }
    }

    /// One line for help texts.
    pub fn doc(self) -> &'static str {
        match self {
            Group::Dynamics => "M, C, G, inverse and forward dynamics, C qd + G + friction, friction (the default)",
            Group::Fused => "M, C and G in one pass (costs nearly as much as the three it fuses)",
            Group::Regressor => "regressor, base regressor, parameter tables and <name>_params.json",
            Group::Task => "per frame: pose, Jacobian, Jdot qd (--frames implies it)",
            Group::Derivatives => "d ID / d(q, qd), d FD / d(q, qd, tau)",
        }
    }
}

/// The per-frame task-space functions, by the suffix of their names (`<frame>_pose`, …).
pub const TASK_KINDS: [&str; 3] = ["pose", "jacobian", "jdot_qd"];

/// The name a selection knows a unit's function `name` by: the task kind of a per-frame
/// function (`link7_pose` is `pose`), else the name itself.
pub fn selection_key(name: &str) -> &str {
    TASK_KINDS.iter().copied().find(|k| name.strip_suffix(k).is_some_and(|s| s.ends_with('_'))).unwrap_or(name)
}

/// The group of a unit's function `name` (a per-frame function by its suffix), if any.
pub fn group_of(name: &str) -> Option<Group> {
    if selection_key(name) != name {
        return Some(Group::Task);
    }
    Group::ALL.into_iter().filter(|g| *g != Group::Task).find(|g| g.functions().contains(&name))
}

/// Which functions a unit holds: a set of function names (per-frame ones by kind).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selection {
    names: BTreeSet<&'static str>,
    /// True when `all` was asked for (so a group that does not apply to the options, e.g. the
    /// derivatives with run-time parameters, is left out with a warning instead of an error).
    pub everything: bool,
}

impl Default for Selection {
    /// The `dynamics` group.
    fn default() -> Self {
        Selection::of_groups(&[Group::Dynamics])
    }
}

impl Selection {
    /// Every function of `groups`.
    pub fn of_groups(groups: &[Group]) -> Selection {
        Selection { names: groups.iter().flat_map(|g| g.functions().iter().copied()).collect(), everything: false }
    }

    /// Every function there is.
    pub fn all() -> Selection {
        Selection { everything: true, ..Selection::of_groups(&Group::ALL) }
    }

    /// Parses a list of group and function names (`["dynamics", "jacobian"]`). `option` names
    /// where the list came from, for the error (e.g. `--functions`). An empty list, or an unknown
    /// name, is an error listing the valid names.
    pub fn parse<S: AsRef<str>>(items: &[S], option: &str) -> Result<Selection> {
        let mut sel = Selection { names: BTreeSet::new(), everything: false };
        for item in items {
            let item = item.as_ref().trim();
            if item == "all" {
                sel = Selection::all();
                continue;
            }
            if let Some(g) = Group::ALL.into_iter().find(|g| g.id() == item) {
                sel.names.extend(g.functions().iter().copied());
                continue;
            }
            match Group::ALL.iter().flat_map(|g| g.functions().iter()).find(|f| **f == item) {
                Some(f) => {
                    sel.names.insert(f);
                }
                None => return Err(Self::unknown(item, option)),
            }
        }
        if sel.names.is_empty() {
            return Err(Error::Option {
                option: option.into(),
                problem: "no function is selected".into(),
                fix: format!("name at least one group or function: {}", Self::valid()),
            });
        }
        Ok(sel)
    }

    fn valid() -> String {
        let groups: Vec<&str> = Group::ALL.iter().map(|g| g.id()).chain(["all"]).collect();
        let fns: Vec<&str> = Group::ALL.iter().flat_map(|g| g.functions().iter().copied()).collect();
        format!("groups {}; functions {}", groups.join(", "), fns.join(", "))
    }

    fn unknown(item: &str, option: &str) -> Error {
        let shown = crate::back::names::comment_text(item);
        Error::Option {
            option: option.into(),
            problem: format!("unknown function or group \"{shown}\""),
            fix: format!("use {}", Self::valid()),
        }
    }

    /// Adds every function of `group`.
    pub fn add(&mut self, group: Group) {
        self.names.extend(group.functions().iter().copied());
    }

    /// Removes every function of `group`.
    pub fn remove(&mut self, group: Group) {
        for f in group.functions() {
            self.names.remove(f);
        }
    }

    /// True when the function `name` (or, for the task group, the kind `pose`, `jacobian`,
    /// `jdot_qd`) is selected.
    pub fn wants(&self, name: &str) -> bool {
        self.names.contains(name)
    }

    /// True when the unit's function `name` (per-frame ones by their kind, [`selection_key`]) is
    /// selected.
    pub fn holds(&self, name: &str) -> bool {
        self.wants(selection_key(name))
    }

    /// True when at least one function of `group` is selected.
    pub fn has(&self, group: Group) -> bool {
        group.functions().iter().any(|f| self.names.contains(f))
    }

    /// The selected functions of `group`, in print order.
    pub fn of(&self, group: Group) -> Vec<&'static str> {
        group.functions().iter().copied().filter(|f| self.names.contains(f)).collect()
    }

    /// What the selection holds, for the header of a unit: each group, with the functions
    /// chosen when only some of them are, e.g. `dynamics, task (jacobian)`.
    pub fn describe(&self) -> String {
        let parts: Vec<String> = Group::ALL
            .iter()
            .filter(|g| self.has(**g))
            .map(|&g| {
                let chosen = self.of(g);
                if chosen.len() == g.functions().len() {
                    g.id().to_string()
                } else {
                    format!("{} ({})", g.id(), chosen.join(", "))
                }
            })
            .collect();
        parts.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_names_and_errors() {
        let d = Selection::default();
        assert!(d.has(Group::Dynamics) && !d.has(Group::Regressor) && !d.has(Group::Task));
        assert_eq!(d.describe(), "dynamics");
        let s = Selection::parse(&["gravity", "mass_matrix", "task"], "--functions").unwrap();
        assert_eq!(s.describe(), "dynamics (mass_matrix, gravity), task");
        assert!(s.wants("pose") && !s.wants("inverse_dynamics"));
        assert_eq!(
            Selection::parse(&["all"], "x").unwrap().describe(),
            "dynamics, fused, regressor, task, derivatives"
        );
        let e = Selection::parse(&["gravity", "mass"], "--functions").unwrap_err().to_string();
        assert!(e.contains("\"mass\"") && e.contains("mass_matrix") && e.contains("derivatives"), "{e}");
        assert!(Selection::parse::<&str>(&[], "--functions").is_err());
        assert_eq!(group_of("link7_jdot_qd"), Some(Group::Task));
        assert_eq!(group_of("base_regressor"), Some(Group::Regressor));
        assert_eq!(group_of("mass_coriolis_gravity"), Some(Group::Fused));
        assert_eq!(group_of("pose"), None);
    }
}
