//! The models the application runs: every generated model with a default configuration
//! beside its `.lag` file (`models/<name>.toml`). The build script lists them
//! (`with_configured_models!`), so adding such a model needs no edit here; everything the
//! application asks of one goes through the runtime's [`GeneratedModel`] contract.

use std::fmt;

use flexdyn_runtime::GeneratedModel;
use flexdyn_runtime::basis::Theory;

use super::AppError;
use crate::input;

/// What the application knows of a model before it picks the model's type.
struct Entry {
    /// The module name in `flexdyn::models` (the model's `NAME`).
    name: &'static str,
    /// The default configuration text (the TOML file beside the model).
    toml: &'static str,
    /// The model's basis families, in declaration order.
    families: &'static [&'static str],
    /// Whether it is a closed chain (constraints, and inputs a controller sets).
    closed: bool,
}

/// `true` for an entry of `with_configured_models!` marked `: closed`.
macro_rules! is_closed {
    () => {
        false
    };
    (closed) => {
        true
    };
}

macro_rules! entries {
    ($($m:ident => $toml:literal $(: $kind:ident)?),* $(,)?) => {
        &[$(Entry {
            name: <crate::models::$m::Model as GeneratedModel<
                { crate::models::$m::N },
                { crate::models::$m::P },
            >>::NAME,
            toml: include_str!($toml),
            families: <crate::models::$m::Model as GeneratedModel<
                { crate::models::$m::N },
                { crate::models::$m::P },
            >>::BASIS_FAMILIES,
            closed: is_closed!($($kind)?),
        }),*]
    };
}

/// Every model the application runs, in file order (the order of [`ModelKind::all`]).
const MODELS: &[Entry] = flexdyn_models::with_configured_models!(entries);

/// A model the application runs (see the module docs); names it in errors and output.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ModelKind(usize);

impl ModelKind {
    /// `compliant_3rpr`: the paper's equations (3.17) with Timoshenko modes, the default.
    pub const TIMOSHENKO: ModelKind = ModelKind::known("compliant_3rpr");
    /// `compliant_3rpr_eb`: the Euler–Bernoulli equations (3.20), which Figures 4–10 compare
    /// with (3.17).
    pub const EULER_BERNOULLI: ModelKind = ModelKind::known("compliant_3rpr_eb");
    /// `compliant_3rpr_free`: the stage as a closed chain, its rigid motion free and driven
    /// by actuator forces from a tracking controller (Figure 10b).
    pub const FREE: ModelKind = ModelKind::known("compliant_3rpr_free");

    /// The model of a name the application's own commands rely on; a name missing from the
    /// table fails the build (this is a constant evaluation).
    const fn known(name: &str) -> ModelKind {
        let mut i = 0;
        while i < MODELS.len() {
            if str_eq(MODELS[i].name, name) {
                return ModelKind(i);
            }
            i += 1;
        }
        panic!("a model the application names has no default configuration in models/")
    }

    /// Every model, in file order.
    pub fn all() -> impl Iterator<Item = ModelKind> {
        (0..MODELS.len()).map(ModelKind)
    }

    /// The model's place in [`ModelKind::all`] (the index of the application's tables).
    pub(crate) fn index(self) -> usize {
        self.0
    }

    fn entry(self) -> &'static Entry {
        &MODELS[self.0]
    }

    /// The model's module name in `flexdyn::models`.
    pub fn name(self) -> &'static str {
        self.entry().name
    }

    /// The model of a generated module's `NAME`, if the application runs it.
    pub fn of_name(name: &str) -> Option<ModelKind> {
        Self::all().find(|k| k.name() == name)
    }

    /// Parses a model name, suggesting the nearest one when it is unknown.
    pub fn parse(s: &str) -> Result<Self, AppError> {
        Self::of_name(s).ok_or_else(|| AppError::UnknownName {
            what: "model",
            name: input::shown(s),
            suggestion: input::nearest(s, Self::all().map(|k| k.name())).map(str::to_string),
            valid: Self::all().map(|k| k.name().to_string()).collect(),
        })
    }

    /// The beam theory of the model's mode shapes, from its basis families
    /// ([`Theory::of_bases`]; Timoshenko for a model whose bases are neither set).
    pub fn theory(self) -> Theory {
        Theory::of_bases(self.entry().families).unwrap_or(Theory::Timoshenko)
    }

    /// Whether the model is a closed chain: constraints, solved by the application's
    /// constrained path (`app::closed`), with inputs set by a controller (`[control]`).
    pub fn is_closed(self) -> bool {
        self.entry().closed
    }

    /// The closed-chain models, in file order.
    pub fn closed_chains() -> impl Iterator<Item = ModelKind> {
        Self::all().filter(|k| k.is_closed())
    }

    /// The default configuration text of this model (the TOML file in `models/`).
    pub fn default_toml(self) -> &'static str {
        self.entry().toml
    }
}

impl Default for ModelKind {
    fn default() -> Self {
        Self::TIMOSHENKO
    }
}

impl fmt::Debug for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ModelKind({})", self.name())
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `a == b` in a constant evaluation.
const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_model_with_a_configuration_is_listed_in_file_order() {
        let names: Vec<&str> = ModelKind::all().map(ModelKind::name).collect();
        assert_eq!(
            names,
            [
                "compliant_3rpr",
                "compliant_3rpr_eb",
                "compliant_3rpr_free",
                "compliant_3rpr_full"
            ]
        );
        let closed: Vec<&str> = ModelKind::closed_chains().map(ModelKind::name).collect();
        assert_eq!(closed, ["compliant_3rpr_free"]);
        assert_eq!(ModelKind::TIMOSHENKO.theory(), Theory::Timoshenko);
        assert_eq!(ModelKind::EULER_BERNOULLI.theory(), Theory::EulerBernoulli);
        for k in ModelKind::all() {
            assert!(
                k.default_toml()
                    .contains(&format!("model = \"{}\"", k.name()))
            );
        }
    }
}
