//! Scenario files: TOML, validated and resolved completely before a run
//! starts.
//!
//! # Design
//! A scenario is read in four stages, and any error stops it before the
//! simulation starts, naming the key path and the reason:
//! 1. TOML text → a value tree (`tree`); `extends = "<name or path>"`
//!    merges the file over its base, and `--set key=value` overrides are
//!    applied to the tree.
//! 2. The tree → typed structs with `deny_unknown_fields` ([`schema`],
//!    [`controller`]), through `serde_path_to_error`, so a wrong type or an
//!    unknown key is reported with its path
//!    (`controller.speed.reaching.delta0`).
//! 3. The typed structs → erl-core `DriveSettings` and im-plant parameters
//!    (`resolve`), each validated by its own `try_build` (`validate`);
//!    their errors name the parameter by the same path. The events are
//!    checked by applying them to the plant exactly as the run does:
//!    cumulatively, in time order.
//! 4. The result is a [`Scenario`]: the run's [`HostCase`] and a small
//!    [`RunMeta`] record. Nothing downstream reads the file's structs.
//!
//! The plant and the controller have separate parameter sets, so the plant
//! can differ from what the controller believes.

pub mod builtin;
pub mod controller;
pub mod designed;
pub mod nameplate;
mod resolve;
pub mod schema;
mod tree;
mod validate;

use std::fmt;

pub use builtin::{BUILTIN, list};
pub use closed_loop::board::Sampling;
pub use controller::{ReachingKind, ReachingSection, SwitchingKind};
pub use resolve::{HostCase, apply_machine_patch, scale_machine};
pub use schema::{
    CompareSection, ConventionalGain, GridSection, Initial, Kind, ReferenceKind, ScenarioFile,
    VariantSection,
};
pub use tree::set_value;

/// An error in a scenario: where, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    /// The file (or built-in name) being read.
    pub source: String,
    /// The key path, e.g. `controller.speed.k_omega` (empty for a syntax error).
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.source, self.reason)
        } else {
            write!(f, "{}: {}: {}", self.source, self.key, self.reason)
        }
    }
}

impl std::error::Error for ScenarioError {}

pub(crate) fn err(
    source: &str,
    key: impl Into<String>,
    reason: impl Into<String>,
) -> ScenarioError {
    ScenarioError {
        source: source.to_string(),
        key: key.into(),
        reason: reason.into(),
    }
}

/// The reaching laws and boundary layers of the loops a run uses (the
/// outer loop of its reference kind and that mode's current loops).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveLaws {
    /// The outer (speed or position) loop's law, in the file's flat form.
    pub outer: ReachingSection,
    /// The d-current law.
    pub d: ReachingSection,
    /// The q-current law.
    pub q: ReachingSection,
}

/// What a run needs besides its [`HostCase`]: names, the reference as
/// written, and the settings of `compare`, variants and the `dol` grid.
#[derive(Clone, Debug)]
pub struct RunMeta {
    /// The scenario's name (output file stem).
    pub name: String,
    /// Its description; the first line is what `list` prints.
    pub description: String,
    /// `drive` or `dol`.
    pub kind: Kind,
    /// End time (s).
    pub duration: f64,
    /// Which loop the reference drives.
    pub reference: ReferenceKind,
    /// The reference steps `[t (s), value]`.
    pub reference_steps: Vec<[f64; 2]>,
    /// The load steps `[t (s), T_L (N·m)]`.
    pub load_steps: Vec<[f64; 2]>,
    /// The laws of the loops this run uses.
    pub laws: ActiveLaws,
    /// The reference PIs, whichever law is selected (the `pi` variant).
    pub pi: (
        erl_core::pi::SpeedPiSettings,
        erl_core::pi::CurrentPiSettings,
    ),
    /// The comparison settings.
    pub compare: CompareSection,
    /// The named variants.
    pub variants: Vec<VariantSection>,
    /// The grid of the `dol` run.
    pub grid: GridSection,
    /// The validated `[nameplate]`, if the file has one.
    pub nameplate: Option<nameplate::Nameplate>,
    /// The `[commission]` options (defaults when absent).
    pub commission: schema::CommissionSection,
}

/// A scenario that has been read, validated and resolved completely.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Where it came from.
    pub source: String,
    /// The merged value tree, for variants (dotted-key edits).
    pub tree: toml::Table,
    /// The run.
    pub case: HostCase,
    /// Everything else about it.
    pub meta: RunMeta,
}

impl Scenario {
    /// Reads a built-in scenario by name, or a file by path, applies the
    /// `--set` overrides and validates everything.
    pub fn load(name_or_path: &str, overrides: &[(String, String)]) -> Result<Self, ScenarioError> {
        let (source, mut tree) = tree::read_tree(name_or_path, 0)?;
        for (k, v) in overrides {
            tree::set_key(&mut tree, k, v).map_err(|reason| err(&source, k.clone(), reason))?;
        }
        Self::from_tree(source, tree)
    }

    /// Validates and resolves a value tree.
    pub fn from_tree(source: String, tree: toml::Table) -> Result<Self, ScenarioError> {
        let de = toml::Value::Table(tree.clone());
        let file: ScenarioFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let key = if key == "." { String::new() } else { key };
            err(&source, key, e.into_inner().to_string())
        })?;
        let (case, meta) = resolve::resolve(&source, &file)?;
        Ok(Self {
            source,
            tree,
            case,
            meta,
        })
    }

    /// The variant `v`'s scenario: this one with the variant's overrides.
    pub fn variant(&self, v: &VariantSection) -> Result<Self, ScenarioError> {
        let mut tree = self.tree.clone();
        tree.remove("variants");
        let source = format!("{} (variant {})", self.source, v.name);
        for (k, value) in &v.set {
            set_value(&mut tree, k, value.clone())
                .map_err(|reason| err(&source, k.clone(), reason))?;
        }
        Self::from_tree(source, tree)
    }

    /// Control period (s).
    pub fn t_s(&self) -> f64 {
        self.case.t_s
    }

    /// Edits the drive's settings (a typed edit: comparison variants, the
    /// fault harness) and checks that they still build.
    pub fn edit_drive(
        &mut self,
        key: &str,
        edit: impl FnOnce(&mut erl_core::DriveSettings),
    ) -> Result<(), ScenarioError> {
        edit(&mut self.case.drive);
        validate::drive(&self.source, &self.case.drive).map_err(|e| ScenarioError {
            reason: format!("{} (after {key})", e.reason),
            ..e
        })
    }
}
