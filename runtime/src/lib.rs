//! Numerics for flexdyn.
//!
//! Everything numeric that generated models need lives here, independent of the code
//! generator: this crate never depends on `flexdyn-codegen`, and generated files call only
//! `flexdyn_runtime::` paths.
//!
//! | module | what it provides |
//! | --- | --- |
//! | [`dynamics`] | the traits a generated model implements and a solver drives |
//! | [`constrained`] | holonomic constraints: q̈ and λ by the Schur complement, projection, consistent initial conditions |
//! | [`model`] | [`GeneratedModel`], the contract tying a generated module's types and names together |
//! | [`basis`] | clamped–clamped Timoshenko and Euler–Bernoulli mode shapes |
//! | [`quadrature`] | Gauss–Legendre rules and modal integrals of products of mode shapes |
//! | [`hinge`] | circular flexure-hinge compliance: Lobontiu, Paros–Weisbord, exact integrals |
//! | [`kinematics`] | inverse kinematics of the 3-RPR stage, analytic first and second derivatives |
//! | [`trajectory`] | platform trajectories, the paper's (5.4) among them |
//! | [`linearize`] | the state-space model `A, B, C, D` about one point of the motion, and the modes of `A` |
//! | [`linearize_constrained`] | the same for a closed chain, on its constraint manifold (coordinate partitioning, the independent coordinates as states) |
//! | [`ode`] | RKF45 with error control, and adapters to `ode_solvers` |
//! | [`perturbation`] | the perturbation series solver for `M q̈ + K0 q = F(t) − ε K(t) q` |
#![warn(missing_docs)]

pub mod basis;
pub mod constrained;
pub mod control;
pub mod dynamics;
pub mod hinge;
pub mod kinematics;
pub mod linearize;
pub mod linearize_constrained;
pub mod model;
pub mod ode;
pub mod perturbation;
pub mod quadrature;
pub mod trajectory;

pub use dynamics::{
    Dynamics, DynamicsError, LinearParametric, ModeShapes, NoMotion, NotLinearParametric,
    ParamError, Prescribed, PrescribedUse, Prescription,
};
pub use model::{BuildError, GeneratedModel, NoShapes, Quantity, SiUnit};

/// Re-exported so generated code and users name the same nalgebra as the runtime.
pub use nalgebra;
