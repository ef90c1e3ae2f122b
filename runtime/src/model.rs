//! The contract every generated model module fulfils: [`GeneratedModel`].
//!
//! A generated module has a `Params` struct, an `Integrals` struct, `Model::new` and tables of
//! names. [`Dynamics`] covers the evaluation; this trait ties the rest together (building a
//! model from values by name, computing its modal integrals from mode shapes, the names,
//! units and docs of everything a tool shows), so that one generic wrapper — the FMI 2.0
//! export in `flexdyn-fmi`, the application's simulation — serves every model without a
//! hand-written list of them. The generator emits the implementation (`codegen/src/emit/contract.rs`).

use crate::dynamics::{Dynamics, DynamicsError, ModeShapes, ParamError};
use crate::quadrature::QuadratureError;

/// A unit as exponents of SI base units (with `rad` kept apart, as FMI's `BaseUnit` does),
/// the factor to them being 1: every unit the DSL knows (`m kg s N J Pa rad W Hz`) is
/// coherent SI.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct SiUnit {
    /// Exponent of kg.
    pub kg: i32,
    /// Exponent of m.
    pub m: i32,
    /// Exponent of s.
    pub s: i32,
    /// Exponent of rad.
    pub rad: i32,
}

impl SiUnit {
    /// The dimensionless unit.
    pub const ONE: SiUnit = SiUnit {
        kg: 0,
        m: 0,
        s: 0,
        rad: 0,
    };

    /// kg^kg · m^m · s^s · rad^rad (a `const fn`, so generated tables are constants).
    pub const fn new(kg: i32, m: i32, s: i32, rad: i32) -> Self {
        Self { kg, m, s, rad }
    }

    /// Whether every exponent is zero.
    pub fn is_one(&self) -> bool {
        *self == Self::ONE
    }
}

/// A named quantity of a model (parameter, coordinate, prescribed coordinate) with its unit
/// as written in the model and in SI base units, and its documentation string.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Quantity {
    /// Flattened name, as `eval` and the CSV use it: `delta_1_2`, `rho1`.
    pub name: &'static str,
    /// The unit as written in the model (`N m / rad`), empty when none is declared.
    pub unit: &'static str,
    /// The unit in SI base units; [`SiUnit::ONE`] when dimensionless or undeclared.
    pub si: SiUnit,
    /// The declared documentation string, empty when none.
    pub doc: &'static str,
}

impl Quantity {
    /// A quantity (a `const fn`, so generated tables are constants).
    pub const fn new(
        name: &'static str,
        unit: &'static str,
        si: SiUnit,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            unit,
            si,
            doc,
        }
    }
}

/// Why a model could not be built from values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// Missing or unknown parameter or integral values.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The modal integrals could not be evaluated with the given mode shapes.
    #[error("modal integrals: {0}")]
    Integrals(#[from] QuadratureError),
    /// `Model::new` refused the values (for example a constant mass that is not positive
    /// definite).
    #[error(transparent)]
    Model(#[from] DynamicsError),
}

/// A generated model: its parameter and integral types, its constructor, its names and units,
/// and (through [`Dynamics`]) its evaluation.
pub trait GeneratedModel<const N: usize, const P: usize>: Dynamics<N, P> + Sized {
    /// The model's `Params` struct.
    type Params: Copy + std::fmt::Debug;
    /// The model's `Integrals` struct.
    type Integrals: Copy + std::fmt::Debug;

    /// The model's name (`model NAME` in the file): a valid identifier.
    const NAME: &'static str;
    /// The model's description string, empty when none.
    const DESCRIPTION: &'static str;
    /// The parameters, in declaration order.
    const PARAMETERS: &'static [Quantity];
    /// The generalized coordinates, in the order of `q`.
    const COORDINATE_QUANTITIES: [Quantity; N];
    /// The prescribed coordinates, in the order of [`crate::Prescribed`].
    const PRESCRIBED_QUANTITIES: [Quantity; P];
    /// Names of the basis families (`phi`, `psi`), in declaration order (the family number
    /// of [`ModeShapes::shape`]).
    const BASIS_FAMILIES: &'static [&'static str];
    /// The highest mode any modal integral reads (0 for a model without bases): the number
    /// of modes a [`ModeShapes`] must provide.
    const MODES: usize;
    /// Names of the modal integrals, in table order.
    const INTEGRALS: &'static [&'static str];
    /// The run-time inputs (`input` statements: actuator forces, a controller's outputs),
    /// in the order of [`GeneratedModel::inputs_mut`]; empty for a model without any.
    const INPUT_QUANTITIES: &'static [Quantity] = &[];
    /// The names of the holonomic constraints (`constraint` statements), in the order of
    /// `constrained::Constraints::CONSTRAINTS`; empty for an open chain. A wrapper that
    /// integrates `M q̈ = rhs` alone must refuse a model with any (it would drop the
    /// constraint forces).
    const CONSTRAINT_NAMES: &'static [&'static str] = &[];

    /// Parameters from a lookup by name; every missing name is reported at once.
    fn params_from_lookup(
        lookup: impl FnMut(&str) -> Option<f64>,
    ) -> Result<Self::Params, ParamError>;
    /// One parameter's value by name.
    fn param(params: &Self::Params, name: &str) -> Option<f64>;
    /// The modal integrals, by quadrature over the given mode shapes.
    fn integrals_compute<S: ModeShapes + ?Sized>(
        params: &Self::Params,
        shapes: &S,
    ) -> Result<Self::Integrals, QuadratureError>;
    /// The modal integrals from a lookup by name (values computed elsewhere).
    fn integrals_from_lookup(
        lookup: impl FnMut(&str) -> Option<f64>,
    ) -> Result<Self::Integrals, ParamError>;
    /// `Model::new`: every constant part computed once.
    fn build(params: Self::Params, integrals: Self::Integrals) -> Result<Self, DynamicsError>;
    /// The parameters this model was built with.
    fn params(&self) -> &Self::Params;
    /// The model's run-time inputs, in the order of [`GeneratedModel::INPUT_QUANTITIES`]
    /// (the generated `Model::inputs`): the forces read them at every evaluation, so a
    /// caller sets them before one. Empty for a model without inputs.
    fn inputs_mut(&mut self) -> &mut [f64] {
        &mut []
    }

    /// Builds the model from parameter values by name and mode shapes (ignored by a model
    /// without bases).
    fn from_lookup<S: ModeShapes + ?Sized>(
        lookup: impl FnMut(&str) -> Option<f64>,
        shapes: &S,
    ) -> Result<Self, BuildError> {
        let params = Self::params_from_lookup(lookup)?;
        let integrals = Self::integrals_compute(&params, shapes)?;
        Ok(Self::build(params, integrals)?)
    }
}

/// Mode shapes of nothing: what a model without bases is built with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoShapes;

impl ModeShapes for NoShapes {
    fn shape(&self, _family: usize, _mode: usize, _deriv: u8, _x: f64) -> f64 {
        f64::NAN
    }

    fn modes(&self) -> usize {
        0
    }

    fn families(&self) -> usize {
        0
    }
}
