//! A generated model's mode shapes from its own parameter values, for callers that have only
//! the model (an FMU, the C library), not the application's configuration.
//!
//! Which shapes fit a model is physics the generator does not know. flexdyn knows one recipe,
//! the 3-RPR link's: clamped–clamped beam modes, Timoshenko for the bases `phi, psi` and
//! Euler–Bernoulli for `phi` alone ([`Theory::of_bases`]), from the link parameters `L`,
//! `rho1` (ρA), `rhoI` (ρI), `EI`, `KAG` — the same shapes the application builds
//! (max |φ| = 1). These combinations are all the shapes depend on, so changing `L`, `EI` or
//! `KAG` changes the modal integrals. A model with bases but without these parameters has no
//! recipe (a [`RecipeError`] that says what would fit).
//!
//! Also here: how the 3-RPR models name their modal coordinates (`delta_i_j`, chain i, mode
//! j) and the shape values at L/2 and L/5 that make the deflection outputs `w{i}_mid`,
//! `w{i}_l5` — one definition for the application's CSV, `linearize` and the FMU.

use super::{Basis, BasisError, LinkProperties, Normalisation, Theory};
use crate::model::{BuildError, GeneratedModel, NoShapes};

/// Which mode shapes a model's modal integrals are computed with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeRecipe {
    /// The model has no bases (a lumped model): no shapes, no integrals.
    Lumped,
    /// The 3-RPR link: clamped–clamped modes of `theory` from `L, rho1, rhoI, EI, KAG`.
    Link {
        /// Timoshenko (`phi, psi`) or Euler–Bernoulli (`phi`).
        theory: Theory,
    },
}

/// A model with basis functions for which flexdyn knows no recipe.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "model `{model}` has basis functions ({families}) but flexdyn knows no recipe for their \
     mode shapes: modal integrals are computed from a model's parameters only for the 3-RPR \
     link (bases `phi, psi` with parameters L, rho1, rhoI, EI, KAG for Timoshenko modes, or \
     `phi` with L, rho1, EI for Euler–Bernoulli modes); rename the bases and parameters to \
     these if they mean the same, or use the model from Rust with your own `ModeShapes`"
)]
pub struct RecipeError {
    /// The model's name.
    pub model: String,
    /// Its basis families, comma-separated.
    pub families: String,
}

impl ShapeRecipe {
    /// The recipe of a model with these basis families (declaration order); `has` says
    /// whether the model has a parameter of that name.
    ///
    /// # Errors
    /// Bases that are not `phi, psi` or `phi`, or without the link parameters.
    pub fn detect(
        model: &str,
        families: &[&str],
        has: impl Fn(&str) -> bool,
    ) -> Result<Self, RecipeError> {
        let theory = Theory::of_bases(families).filter(|t| match t {
            Theory::Timoshenko => ["L", "rho1", "rhoI", "EI", "KAG"].iter().all(|n| has(n)),
            Theory::EulerBernoulli => ["L", "rho1", "EI"].iter().all(|n| has(n)),
        });
        match (families, theory) {
            ([], _) => Ok(ShapeRecipe::Lumped),
            (_, Some(theory)) => Ok(ShapeRecipe::Link { theory }),
            _ => Err(RecipeError {
                model: model.to_string(),
                families: families.join(", "),
            }),
        }
    }

    /// The mode shapes from parameter values by name (`None` when lumped), `modes` per
    /// family (at least one).
    ///
    /// # Errors
    /// Invalid link values (the basis says which).
    pub fn shapes(
        &self,
        param: impl Fn(&str) -> f64,
        modes: usize,
    ) -> Result<Option<Basis>, BasisError> {
        let ShapeRecipe::Link { theory } = *self else {
            return Ok(None);
        };
        let (l, rho_a, ei) = (param("L"), param("rho1"), param("EI"));
        // Only EI, KAG, ρA, ρI and L enter the shapes and frequencies: the link is described
        // by them with density 1, so that area = ρA and second moment = ρI.
        let link = match theory {
            Theory::Timoshenko => {
                let (rho_i, kag) = (param("rhoI"), param("KAG"));
                LinkProperties {
                    length: l,
                    youngs_modulus: ei / rho_i,
                    shear_modulus: kag / rho_a,
                    shear_coefficient: 1.0,
                    area: rho_a,
                    second_moment: rho_i,
                    density: 1.0,
                }
            }
            Theory::EulerBernoulli => LinkProperties {
                length: l,
                youngs_modulus: ei,
                shear_modulus: 1.0,
                shear_coefficient: 1.0,
                area: rho_a,
                second_moment: 1.0,
                density: 1.0,
            },
        };
        Basis::new(&link, theory, modes.max(1), Normalisation::MaxPhi).map(Some)
    }
}

/// Why a model could not be built from its parameter values alone.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FromParamsError {
    /// The model has bases flexdyn knows no shapes for.
    #[error(transparent)]
    Recipe(#[from] RecipeError),
    /// The link parameters give no mode shapes.
    #[error("mode shapes: {0}")]
    Shapes(#[from] BasisError),
    /// Missing parameters, failed quadrature, or `Model::new`'s refusal.
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// Builds a generated model from its parameter values by name alone: its modal integrals by
/// quadrature over the shapes of its [`ShapeRecipe`] (none for a lumped model), which are
/// returned beside it. The one way the FMU and the C library compute integrals.
///
/// # Errors
/// No recipe for the model's bases, missing parameters (all named), link values the shapes
/// refuse, or `Model::new`'s refusal.
pub fn model_from_params<M: GeneratedModel<N, P>, const N: usize, const P: usize>(
    param: impl Fn(&str) -> Option<f64>,
) -> Result<(M, Option<Basis>), FromParamsError> {
    let has = |n: &str| M::PARAMETERS.iter().any(|q| q.name == n);
    let recipe = ShapeRecipe::detect(M::NAME, M::BASIS_FAMILIES, has)?;
    let params = M::params_from_lookup(&param).map_err(BuildError::from)?;
    let shapes = recipe.shapes(|n| M::param(&params, n).unwrap_or(f64::NAN), M::MODES)?;
    let integrals = match &shapes {
        Some(b) => M::integrals_compute(&params, b),
        None => M::integrals_compute(&params, &NoShapes),
    }
    .map_err(BuildError::from)?;
    let model = M::build(params, integrals).map_err(BuildError::from)?;
    Ok((model, shapes))
}

/// `(chain, mode)` of a modal coordinate named `delta_i_j`, both from 1.
pub fn chain_mode(name: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix("delta_")?;
    let (i, j) = rest.split_once('_')?;
    Some((i.parse().ok()?, j.parse().ok()?))
}

/// φ_j(L/2) and φ_j(L/5) for every mode j from 1: the weights of the deflection outputs
/// `w{i}_mid = Σ_j δ_ij φ_j(L/2)` and `w{i}_l5 = Σ_j δ_ij φ_j(L/5)`.
pub fn deflection_shapes(shapes: &Basis, length: f64) -> (Vec<f64>, Vec<f64>) {
    use crate::dynamics::ModeShapes;
    let at = |x: f64| -> Vec<f64> {
        (1..=shapes.modes())
            .map(|j| shapes.shape(0, j, 0, x))
            .collect()
    };
    (at(length / 2.0), at(length / 5.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinate_names() {
        assert_eq!(chain_mode("delta_2_3"), Some((2, 3)));
        assert_eq!(chain_mode("delta_2"), None);
        assert_eq!(chain_mode("gamma_1_1"), None);
    }

    #[test]
    fn recipes_by_bases_and_parameters() {
        let all = |_: &str| true;
        assert_eq!(ShapeRecipe::detect("m", &[], all), Ok(ShapeRecipe::Lumped));
        assert_eq!(
            ShapeRecipe::detect("m", &["phi", "psi"], all),
            Ok(ShapeRecipe::Link {
                theory: Theory::Timoshenko
            })
        );
        let no_kag = |n: &str| n != "KAG";
        assert_eq!(
            ShapeRecipe::detect("m", &["phi"], no_kag),
            Ok(ShapeRecipe::Link {
                theory: Theory::EulerBernoulli
            })
        );
        let e = ShapeRecipe::detect("m", &["phi", "psi"], no_kag).unwrap_err();
        assert!(e.to_string().contains("(phi, psi)"), "{e}");
        assert!(ShapeRecipe::detect("m", &["u"], all).is_err());
    }
}
