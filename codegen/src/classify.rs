//! Classification of each Lagrange residual into mass M, constant stiffness K0, parametric
//! stiffness K(t), coupling N, Coriolis C and forcing F — the [`Derived`] model that
//! emission, the interpreter and the printers consume.
//!
//! Rules, applied term by term to the expanded residual:
//!
//! | the term … | goes to |
//! | --- | --- |
//! | contains q̈_k (linearly) | `mass[k]` (its coefficient) |
//! | contains p̈_m (linearly) | `coupling[m]` |
//! | is `c · q_k` with `c` free of every q and q̇, and of t and prescribed values | `k0[k]` |
//! | is `c · q_k` with `c` free of every q and q̇ but not of t / prescribed values | `kt[k]` |
//! | contains a product of two or more velocities (q̇ or ṗ) | `coriolis` |
//! | anything else (gravity, forces, nonlinear terms) | `forcing`, sign flipped |
//!
//! so that, exactly and symbolically,
//! `residual ≡ Σ_k mass_k q̈_k + Σ_k (k0_k + kt_k) q_k + Σ_m coupling_m p̈_m + coriolis − forcing`.

use crate::check::Checked;
use crate::syntax::ast::Span;

use crate::sym::{Ctx, ExprId};
pub use crate::sym::{Factor, ModalIntegral, Options};

/// One entry of a model table (parameter, coordinate, prescribed coordinate, basis family).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Item {
    /// Flat, Rust-safe name: `delta_1_2`, `rho1`.
    pub name: String,
    /// The declared base name: `delta`.
    pub base: String,
    /// Index values, row-major over the declaration's indices: `[1, 2]`.
    pub indices: Vec<i64>,
    /// The declared unit, as written.
    pub unit: Option<String>,
    /// The declared documentation string.
    pub doc: Option<String>,
}

/// One Lagrange equation, classified.
#[derive(Clone, Debug, PartialEq)]
pub struct Equation {
    /// The coordinate whose equation this is (index into `Derived::coords`).
    pub coord: usize,
    /// `d/dt ∂L/∂q̇ − ∂L/∂q − Q`, expanded.
    pub residual: ExprId,
    /// Length N: the coefficient of q̈_k.
    pub mass: Vec<ExprId>,
    /// Length N: constant stiffness (no t, no prescribed, no q, no velocities).
    pub k0: Vec<ExprId>,
    /// Length N: parametric stiffness (the coefficient depends on prescribed values or t).
    pub kt: Vec<ExprId>,
    /// Length P: the coefficient of the prescribed acceleration p̈_m.
    pub coupling: Vec<ExprId>,
    /// Velocity products (q̇ or ṗ) not already in `kt`.
    pub coriolis: ExprId,
    /// Everything else, moved to the right-hand side (sign flipped).
    pub forcing: ExprId,
}

/// A model derived and classified: the contract between the symbolic passes and emission.
#[derive(Clone, Debug)]
pub struct Derived {
    /// The arena every `ExprId` below points into.
    pub ctx: Ctx,
    /// The model name.
    pub name: String,
    /// The model description.
    pub description: Option<String>,
    /// Parameters, in declaration order (indexed ones row-major); `Atom::Param(i)` is
    /// `params[i]`.
    pub params: Vec<Item>,
    /// Generalized coordinates; `Atom::Coord { index: i, .. }` is `coords[i]`.
    pub coords: Vec<Item>,
    /// Prescribed coordinates; `Atom::Prescribed { index: i, .. }` is `prescribed[i]`.
    pub prescribed: Vec<Item>,
    /// Basis families, in declaration order (the family number).
    pub bases: Vec<Item>,
    /// The modal-integral table, deduplicated, in a deterministic order;
    /// `Atom::ModalIntegral(i)` is `integrals[i]`.
    pub integrals: Vec<ModalIntegral>,
    /// Kinetic energy, linearised: only Num/Atom/Add/Mul/Pow/Func nodes.
    pub kinetic: ExprId,
    /// Potential energy, linearised.
    pub potential: ExprId,
    /// The generalized force on each coordinate (0 if none).
    pub forces: Vec<ExprId>,
    /// One classified equation per coordinate, in coordinate order.
    pub equations: Vec<Equation>,
    /// Whether the mass matrix is constant (no q, no t, no prescribed values).
    pub mass_constant: bool,
    /// Whether the model has the form `M q̈ + K0 q + K(t) q = F(t)` with constant M and K0 and
    /// C, F free of q and q̇ — the form the perturbation solver needs.
    pub linear_parametric: bool,
    /// Why the two flags above are what they are, in one or two sentences.
    pub form_reason: String,
}

/// A derivation error: what went wrong, where in the model, and what to do.
///
/// (Shaped like the front end's `Diagnostic`, into which it converts one to one.)
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct DeriveError {
    /// Stable error code, `E0301`.
    pub code: &'static str,
    /// One sentence: what is wrong.
    pub message: String,
    /// Where in the model source.
    pub span: Span,
    /// The label under the caret.
    pub label: String,
    /// What to do about it.
    pub help: Option<String>,
}

/// Derives and classifies the equations of motion of a checked model.
pub fn derive(checked: &Checked, opts: &Options) -> Result<Derived, Vec<DeriveError>> {
    let _ = (checked, opts);
    Err(vec![DeriveError {
        code: "E0300",
        message: "derivation is under construction".to_string(),
        span: Span::default(),
        label: String::new(),
        help: None,
    }])
}
