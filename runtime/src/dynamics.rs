//! The contract between generated models and the solvers.
//!
//! flexdyn's generator classifies every Lagrange equation as
//!
//! ```text
//! M(t, q) q̈ + K0 q + K(t) q + N a_p + C = F
//! ```
//!
//! (mass, constant stiffness, parametric stiffness from the prescribed motion, coupling to the
//! prescribed accelerations `a_p`, Coriolis and centrifugal terms, everything else). A generated
//! model implements [`Dynamics`]; when its equations have the special form that the perturbation
//! solver needs it also implements [`LinearParametric`]. Solvers are written against these
//! traits only, so another tool drives any generated model the same way.

use nalgebra::{SMatrix, SVector};

use crate::ode::{
    PrescribedTangent, TangentMatrices, finite_difference_prescribed_tangent,
    finite_difference_tangent,
};

/// Values of the `P` prescribed coordinates (known functions of time, the rheonomic drives)
/// and of their first two time derivatives, at one instant, in the model's declaration order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prescribed<const P: usize> {
    /// The prescribed coordinates themselves.
    pub value: SVector<f64, P>,
    /// Their first time derivatives.
    pub rate: SVector<f64, P>,
    /// Their second time derivatives, `a_p`.
    pub accel: SVector<f64, P>,
}

impl<const P: usize> Prescribed<P> {
    /// Every prescribed coordinate held at zero: the motion of a model with nothing prescribed.
    pub fn zero() -> Self {
        Self {
            value: SVector::zeros(),
            rate: SVector::zeros(),
            accel: SVector::zeros(),
        }
    }
}

impl<const P: usize> Default for Prescribed<P> {
    fn default() -> Self {
        Self::zero()
    }
}

/// Which prescribed values, rates and accelerations a model reads, slot by slot, in the
/// model's declaration order. A solver passes it to [`Prescription::at_used`] so a drive may
/// skip what the equations never read (for the 3-RPR stage, the `atan` of every β_i).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrescribedUse<const P: usize> {
    /// Which values `p.value[k]` are read.
    pub value: [bool; P],
    /// Which rates `p.rate[k]` are read.
    pub rate: [bool; P],
    /// Which accelerations `p.accel[k]` are read.
    pub accel: [bool; P],
}

impl<const P: usize> PrescribedUse<P> {
    /// Every slot read: what a model that states nothing is assumed to need.
    pub const ALL: Self = Self {
        value: [true; P],
        rate: [true; P],
        accel: [true; P],
    };

    /// Whether any of value, rate or acceleration of slot `k` is read.
    pub fn any(&self, k: usize) -> bool {
        self.value[k] || self.rate[k] || self.accel[k]
    }
}

/// A known motion of the prescribed coordinates.
///
/// For the 3-RPR stage this is the inverse kinematics of the platform trajectory; any closure
/// `Fn(f64) -> Prescribed<P>` is one too.
pub trait Prescription<const P: usize> {
    /// The prescribed values and derivatives at time `t` (seconds).
    fn at(&self, t: f64) -> Prescribed<P>;

    /// The prescribed motion at `t` where only the parts `used` marks must be correct; the
    /// others may be anything (a drive fills them with NaN). The solvers call this during a
    /// solve with the model's [`Dynamics::PRESCRIBED_USE`]; the default computes everything.
    fn at_used(&self, t: f64, used: &PrescribedUse<P>) -> Prescribed<P> {
        let _ = used;
        self.at(t)
    }
}

impl<const P: usize, F: Fn(f64) -> Prescribed<P>> Prescription<P> for F {
    fn at(&self, t: f64) -> Prescribed<P> {
        self(t)
    }
}

/// The prescription of a model without prescribed coordinates (`P = 0`), for the solvers'
/// `prescription` argument: `simulate(&model, &NoMotion, …)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoMotion;

impl Prescription<0> for NoMotion {
    fn at(&self, _t: f64) -> Prescribed<0> {
        Prescribed::zero()
    }
}

/// Mode shapes that a model's modal integrals are evaluated with.
///
/// A model declares its basis families (for example `phi` and `psi`) in order; `family` is the
/// position in that order. `mode` counts from 1, as the model's mode index does.
pub trait ModeShapes {
    /// The `deriv`-th derivative in `x` of shape `mode` of family `family`, at `x`.
    fn shape(&self, family: usize, mode: usize, deriv: u8, x: f64) -> f64;

    /// Number of modes available in each family; evaluating `mode > modes()` is a caller error.
    fn modes(&self) -> usize;

    /// Number of families this set of shapes provides.
    fn families(&self) -> usize;
}

/// Why a model's equations could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// The mass matrix has no Cholesky factor.
    #[error(
        "the mass matrix is not symmetric positive definite at t = {t} s; check the kinetic \
         energy and the parameter values (densities and lengths must be positive)"
    )]
    SingularMass {
        /// Time of the evaluation, in seconds.
        t: f64,
    },
    /// A constant mass matrix, factored once per parameter set, has no Cholesky factor.
    #[error(
        "the constant mass matrix is not symmetric positive definite; \
         check the kinetic energy and the parameter values (densities, lengths, modal \
         integrals must give a positive kinetic energy)"
    )]
    ConstantMassNotPositiveDefinite,
    /// A state, prescribed value or result is NaN or infinite.
    #[error("{what} is not finite at t = {t} s")]
    NonFinite {
        /// Time of the evaluation, in seconds.
        t: f64,
        /// What was found not finite, for example `q[delta_1_2]`.
        what: String,
    },
}

/// A mechanical system of `N` generalized coordinates driven by `P` prescribed coordinates.
pub trait Dynamics<const N: usize, const P: usize> {
    /// Names of the generalized coordinates, in the order of `q`.
    const COORDINATES: [&'static str; N];
    /// Names of the prescribed coordinates, in the order of [`Prescribed`].
    const PRESCRIBED: [&'static str; P];
    /// Which prescribed values, rates and accelerations [`mass`](Dynamics::mass),
    /// [`rhs`](Dynamics::rhs) and [`accelerations`](Dynamics::accelerations) read (generated
    /// models state it from the expressions they print); by default all of them.
    const PRESCRIBED_USE: PrescribedUse<P> = PrescribedUse::ALL;

    /// The mass matrix `M(t, q)`, symmetric.
    fn mass(&self, t: f64, q: &SVector<f64, N>, p: &Prescribed<P>) -> SMatrix<f64, N, N>;

    /// Everything but the mass term, on the right: `F − K0 q − K(t) q − N a_p − C`, so that
    /// `M q̈ = rhs`.
    fn rhs(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> SVector<f64, N>;

    /// The accelerations `q̈ = M⁻¹ rhs`.
    fn accelerations(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> Result<SVector<f64, N>, DynamicsError> {
        let m = self.mass(t, q, p);
        let f = self.rhs(t, q, qd, p);
        let chol = m.cholesky().ok_or(DynamicsError::SingularMass { t })?;
        Ok(chol.solve(&f))
    }

    /// Whether [`tangent`](Dynamics::tangent) is exact (a generated Jacobian) rather than the
    /// finite-difference default; solvers count the `4 N` right-hand-side evaluations of each
    /// finite-difference tangent in their statistics when it is not.
    const EXACT_TANGENT: bool = false;

    /// The tangent matrices of the residual `R(q̈, q̇, q, t) = M q̈ − rhs` at one point: `M`,
    /// `∂R/∂q` (with `∂(M q̈)/∂q` for a state-dependent mass) and `∂R/∂q̇`, which the implicit
    /// integrators' Newton iterations use.
    ///
    /// The default is [`finite_difference_tangent`], the fallback for hand-written models;
    /// generated models override it with their symbolic Jacobians and set
    /// [`EXACT_TANGENT`](Dynamics::EXACT_TANGENT).
    fn tangent(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        qdd: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> TangentMatrices<N> {
        finite_difference_tangent(self, t, q, qd, qdd, p)
    }

    /// The derivatives of the same residual `R = M q̈ − rhs` with respect to each prescribed
    /// value, rate and acceleration (columns in [`PRESCRIBED`](Dynamics::PRESCRIBED) order):
    /// the input matrices of a linearisation (`∂q̈/∂p = −M⁻¹ ∂R/∂p`, see
    /// [`prescribed_acceleration_jacobian`](crate::ode::prescribed_acceleration_jacobian)).
    ///
    /// The default is [`finite_difference_prescribed_tangent`]; generated models override it
    /// with their symbolic derivatives (exact when [`EXACT_TANGENT`](Dynamics::EXACT_TANGENT)).
    fn prescribed_tangent(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        qdd: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> PrescribedTangent<N, P> {
        finite_difference_prescribed_tangent(self, t, q, qd, qdd, p)
    }

    /// Kinetic and potential energy `(T, V)` at one state, in joules.
    fn energy(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> (f64, f64);

    /// The model viewed as `M q̈ + K0 q + K(t) q = f(t)`, or the reason it is not of that form.
    fn linear_parametric(&self) -> Result<&dyn LinearParametric<N, P>, NotLinearParametric> {
        Err(NotLinearParametric {
            reason: "this model does not provide a linear parametric form".into(),
        })
    }
}

/// The reason a model is not of the form the perturbation solver needs.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the model is not of the form M q̈ + K0 q + K(t) q = f(t): {reason}")]
pub struct NotLinearParametric {
    /// Which term breaks the form, in words.
    pub reason: String,
}

/// Models whose equations read `M q̈ + K0 q + K(t) q = f(t)`: constant mass and stiffness, a
/// parametric stiffness and an excitation that depend only on time (through the prescribed motion),
/// nothing that depends on `q̇` and nothing nonlinear in `q`.
pub trait LinearParametric<const N: usize, const P: usize> {
    /// The constant mass matrix `M`.
    fn mass_matrix(&self) -> SMatrix<f64, N, N>;
    /// The constant stiffness `K0`.
    fn stiffness(&self) -> SMatrix<f64, N, N>;
    /// The parametric stiffness `K(t)`.
    fn parametric_stiffness(&self, t: f64, p: &Prescribed<P>) -> SMatrix<f64, N, N>;
    /// The excitation `f(t) = F − N a_p − C`, evaluated at `q = q̇ = 0` (the generated
    /// `Model::forces` is `F` alone).
    fn excitation(&self, t: f64, p: &Prescribed<P>) -> SVector<f64, N>;
}

/// Why a parameter set could not be built from named values.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParamError {
    /// Some parameters were given no value.
    #[error("missing value for parameter(s): {}", names.join(", "))]
    Missing {
        /// Every missing name, in declaration order.
        names: Vec<String>,
    },
    /// A name that is not a parameter of the model.
    #[error("`{name}` is not a parameter of this model; the parameters are: {}", valid.join(", "))]
    Unknown {
        /// The name asked for.
        name: String,
        /// The model's parameter names.
        valid: Vec<String>,
    },
}

/// Looks every name up, in order, and reports all the missing ones at once. Generated
/// `Params::from_lookup` and `Integrals::from_lookup` are built on it.
pub fn lookup_all<const K: usize>(
    names: &[&'static str; K],
    mut lookup: impl FnMut(&str) -> Option<f64>,
) -> Result<[f64; K], ParamError> {
    let values = names.map(&mut lookup);
    let missing: Vec<String> = names
        .iter()
        .zip(values.iter())
        .filter(|(_, v)| v.is_none())
        .map(|(n, _)| n.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(ParamError::Missing { names: missing });
    }
    Ok(values.map(|v| v.unwrap_or_default()))
}
