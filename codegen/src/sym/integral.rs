//! Integral linearisation: integrals of expanded bodies become sums of named modal
//! integrals (products of basis functions and a power of the variable).

use super::ExprId;

/// One basis-function factor of a modal integral: `family[mode]` differentiated `deriv`
/// times.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct Factor {
    /// Family number (declaration order of the bases).
    pub family: u32,
    /// Mode number, as the index value written in the model.
    pub mode: i64,
    /// Order of the spatial derivative.
    pub deriv: u32,
}

/// A named modal integral `∫_lo^hi x^n Π factors dx`, evaluated by the runtime by
/// quadrature once per parameter set.
#[derive(Clone, Debug, PartialEq)]
pub struct ModalIntegral {
    /// Deterministic, readable, Rust-safe name, e.g. `i_phi_1_dpsi_2_x1`.
    pub name: String,
    /// The basis factors, sorted (∫φ_jφ_k and ∫φ_kφ_j are one integral).
    pub factors: Vec<Factor>,
    /// The power of the integration variable.
    pub x_power: u32,
    /// Lower bound (numbers and parameters only).
    pub lo: ExprId,
    /// Upper bound (numbers and parameters only).
    pub hi: ExprId,
    /// Human-readable form, e.g. `∫_0^L phi_1 phi_2' x dx`.
    pub text: String,
}

/// Builds the modal-integral table while linearising expressions.
#[derive(Clone, Debug, Default)]
pub struct Linearizer {
    /// The table so far, in order of first appearance.
    pub integrals: Vec<ModalIntegral>,
}
