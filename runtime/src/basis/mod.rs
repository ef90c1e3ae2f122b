//! Clamped–clamped beam mode shapes: Timoshenko (paper 3.14–3.16, Appendix B, corrected by
//! docs/errata.md §3.14–3.16 and B.4–B.6) and Euler–Bernoulli.
//!
//! A basis is built once per parameter set and then evaluated at any `x ∈ [0, L]`, any
//! derivative order, in closed form, through the [`ModeShapes`] trait that generated models call.
//!
//! # Conventions
//!
//! - The frequency parameter is `p² = ρAω²L⁴/(EI)` (docs/errata.md §3.14); in the Euler–Bernoulli limit
//!   `p = (β_jL)²`.
//! - Shear and rotary parameters: `b² = EI/(KAGL²)`, `r² = I/(AL²)` (3.16).
//! - Timoshenko families: 0 is `φ` (transverse, dimensionless), 1 is `ψ` (section rotation,
//!   1/m). Euler–Bernoulli families: 0 is `φ`, 1 is `ψ = φ′`, so either basis can drive a model
//!   written with `φ` and `ψ`.
//! - Modes count from 1. Roots are found without gaps by a phase-controlled scan for sign
//!   changes (with a check for close pairs that do not change sign, and a rejection of
//!   singular crossings) followed by Brent's method to full precision; for the Timoshenko beam
//!   this continues through the second-spectrum cut-off `ω² = KAG/(ρI)`.
//! - Normalisation ([`Normalisation`]): `max |φ| = 1` by default, or mass-normalised
//!   (`ρA∫φ² + ρI∫ψ² = 1` for Timoshenko, `ρA∫φ² = 1` for Euler–Bernoulli). Sign convention,
//!   for both: the first lobe of `φ` (the one nearest `x = 0`) is positive.
//!
//! ```
//! use flexdyn_runtime::basis::{EulerBernoulliBasis, LinkProperties, Normalisation};
//! use flexdyn_runtime::ModeShapes;
//! let link = LinkProperties::table1();
//! let eb = EulerBernoulliBasis::new(&link, 3, Normalisation::MaxPhi).unwrap();
//! assert!((eb.beta_l(1) - 4.730040744862704).abs() < 1e-12);
//! assert!(eb.shape(0, 1, 0, 0.0).abs() < 1e-14); // clamped end
//! ```

mod euler_bernoulli;
pub mod recipe;
mod roots;
mod shape;
mod timoshenko;

pub use euler_bernoulli::{EulerBernoulliBasis, euler_bernoulli_beta_l};
pub use timoshenko::{TimoshenkoBasis, timoshenko_p_roots, truncation_shift};

use crate::dynamics::ModeShapes;

/// Material and section properties of one link, in SI units.
///
/// The field names follow the paper's Table 1 (L, E, G, K, A, I, ρ); [`LinkProperties::table1`]
/// gives the printed values.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinkProperties {
    /// Link length `L`, m.
    pub length: f64,
    /// Young's modulus `E`, Pa.
    pub youngs_modulus: f64,
    /// Shear modulus `G`, Pa.
    pub shear_modulus: f64,
    /// Timoshenko shear coefficient `K` (dimensionless; 5/6 for a rectangle, 0.83 in Table 1).
    pub shear_coefficient: f64,
    /// Cross-section area `A`, m².
    pub area: f64,
    /// Second moment of area `I` about the bending axis, m⁴.
    pub second_moment: f64,
    /// Density `ρ`, kg/m³.
    pub density: f64,
}

/// The names `--set` and [`LinkProperties::set`] accept, in Table 1's order.
pub const PARAMETER_NAMES: [&str; 7] = ["L", "E", "G", "K", "A", "I", "rho"];

/// The valid range of every link parameter, as stated in error messages.
pub const PARAMETER_RANGE: &str = "finite and > 0";

impl LinkProperties {
    /// The link of the paper's Table 1 as printed, including `G = 2.6e9 Pa` (`docs/errata.md`
    /// §Table 1 explains why about 2.6e10 is the physical value; override it with [`LinkProperties::set`]).
    pub fn table1() -> Self {
        Self {
            length: 0.05249,
            youngs_modulus: 7.1e10,
            shear_modulus: 2.6e9,
            shear_coefficient: 0.83,
            area: 1.8e-5,
            second_moment: 1.35e-11,
            density: 2770.0,
        }
    }

    /// Sets the parameter called `name` (one of [`PARAMETER_NAMES`]) to `value`, validating it,
    /// so that command lines and configuration files share one set of names and checks.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), BasisError> {
        let (canonical, slot) = match name {
            "L" => ("L", &mut self.length),
            "E" => ("E", &mut self.youngs_modulus),
            "G" => ("G", &mut self.shear_modulus),
            "K" => ("K", &mut self.shear_coefficient),
            "A" => ("A", &mut self.area),
            "I" => ("I", &mut self.second_moment),
            "rho" => ("rho", &mut self.density),
            _ => {
                return Err(BasisError::UnknownParameter {
                    name: name.to_string(),
                });
            }
        };
        check_positive(canonical, value)?;
        *slot = value;
        Ok(())
    }

    /// The value of the parameter called `name` (one of [`PARAMETER_NAMES`]).
    pub fn get(&self, name: &str) -> Result<f64, BasisError> {
        Ok(match name {
            "L" => self.length,
            "E" => self.youngs_modulus,
            "G" => self.shear_modulus,
            "K" => self.shear_coefficient,
            "A" => self.area,
            "I" => self.second_moment,
            "rho" => self.density,
            _ => {
                return Err(BasisError::UnknownParameter {
                    name: name.to_string(),
                });
            }
        })
    }

    /// Checks that every parameter is positive and finite; the error names the first that is not.
    pub fn validate(&self) -> Result<(), BasisError> {
        for name in PARAMETER_NAMES {
            check_positive(name, self.get(name)?)?;
        }
        Ok(())
    }

    /// Bending stiffness `EI`, N·m².
    pub fn ei(&self) -> f64 {
        self.youngs_modulus * self.second_moment
    }

    /// Shear stiffness `KAG`, N.
    pub fn kag(&self) -> f64 {
        self.shear_coefficient * self.area * self.shear_modulus
    }

    /// Mass per unit length `ρA`, kg/m (the paper's ρ1).
    pub fn rho_a(&self) -> f64 {
        self.density * self.area
    }

    /// Rotary inertia per unit length `ρI`, kg·m.
    pub fn rho_i(&self) -> f64 {
        self.density * self.second_moment
    }

    /// Rotary parameter `r² = I/(AL²)` (3.16).
    pub fn r2(&self) -> f64 {
        self.second_moment / (self.area * self.length * self.length)
    }

    /// Shear parameter `b² = EI/(KAGL²)` (3.16).
    pub fn b2(&self) -> f64 {
        self.ei() / (self.kag() * self.length * self.length)
    }

    /// `ω = p·√(EI/(ρA))/L²`: converts the frequency parameter `p` to rad/s.
    pub fn omega_from_p(&self, p: f64) -> f64 {
        p * (self.ei() / self.rho_a()).sqrt() / (self.length * self.length)
    }

    /// The second-spectrum cut-off `ω_c = √(KAG/(ρI))`, rad/s, above which the Timoshenko
    /// wave number `s1` is imaginary.
    pub fn cutoff_omega(&self) -> f64 {
        (self.kag() / self.rho_i()).sqrt()
    }
}

impl Default for LinkProperties {
    fn default() -> Self {
        Self::table1()
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), BasisError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(BasisError::InvalidParameter {
            name,
            value,
            range: PARAMETER_RANGE,
        })
    }
}

/// Which beam theory a basis follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Theory {
    /// Timoshenko beam: shear deformation and rotary inertia.
    Timoshenko,
    /// Euler–Bernoulli beam: no shear deformation, no rotary inertia, `ψ = φ′`.
    EulerBernoulli,
}

impl Theory {
    /// The theory whose shapes a model with these basis families (in declaration order)
    /// reads: `phi, psi` (deflection and cross-section rotation) are Timoshenko modes, `phi`
    /// alone Euler–Bernoulli modes; `None` for any other set. The one rule that the
    /// application and the FMU recipe both follow.
    pub fn of_bases(families: &[&str]) -> Option<Theory> {
        match families {
            ["phi", "psi"] => Some(Theory::Timoshenko),
            ["phi"] => Some(Theory::EulerBernoulli),
            _ => None,
        }
    }

    /// The name used on the command line and in JSON output.
    pub fn name(self) -> &'static str {
        match self {
            Theory::Timoshenko => "timoshenko",
            Theory::EulerBernoulli => "euler-bernoulli",
        }
    }
}

/// Which clamped–clamped Timoshenko frequency equation to solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub enum FrequencyEquation {
    /// The full theory of (B.1)/(B.2), with the ω⁴ term kept (docs/errata.md §3.15, B.5 corrected).
    #[default]
    Full,
    /// The paper's printed (3.15): the truncated model (B.3), ω⁴ term dropped. Its `ψ` is
    /// built from the second equation of (B.1), as in (B.6).
    Truncated,
}

/// How mode shapes are scaled. In both cases the first lobe of `φ` is positive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub enum Normalisation {
    /// `max_{x∈[0,L]} |φ(x)| = 1`.
    #[default]
    MaxPhi,
    /// Unit modal mass: `ρA∫φ² + ρI∫ψ² = 1` (Timoshenko) or `ρA∫φ² = 1` (Euler–Bernoulli),
    /// in kg·(unit of φ)², so that the modal stiffness is `ω²`.
    Mass,
}

/// Why a basis could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BasisError {
    /// A link parameter is out of its valid range.
    #[error("invalid link parameter {name} = {value}: it must be {range}")]
    InvalidParameter {
        /// The parameter's name (one of [`PARAMETER_NAMES`]).
        name: &'static str,
        /// The value given.
        value: f64,
        /// The valid range, in words.
        range: &'static str,
    },
    /// A parameter name that is not one of [`PARAMETER_NAMES`].
    #[error("unknown link parameter `{name}`; the parameters are L, E, G, K, A, I, rho")]
    UnknownParameter {
        /// The name given.
        name: String,
    },
    /// Zero modes were requested.
    #[error("the number of modes must be at least 1 (got {requested})")]
    InvalidModeCount {
        /// The count given.
        requested: usize,
    },
    /// The root scan ended before finding every requested mode.
    #[error(
        "found only {found} of {requested} roots of the frequency equation below p = {p_max:e}; \
         the parameters may be extreme (check L, I, A, G)"
    )]
    RootsNotFound {
        /// Roots found.
        found: usize,
        /// Roots requested.
        requested: usize,
        /// Where the scan stopped.
        p_max: f64,
    },
    /// A mode shape could not be formed at a root.
    #[error("mode {mode} (p = {p:e}): {reason}")]
    ShapeFailed {
        /// The mode number, from 1.
        mode: usize,
        /// Its frequency parameter.
        p: f64,
        /// What went wrong.
        reason: String,
    },
}

/// A basis of either theory, so that callers choose the theory at run time.
#[derive(Clone, Debug, PartialEq)]
pub enum Basis {
    /// A Timoshenko basis.
    Timoshenko(TimoshenkoBasis),
    /// An Euler–Bernoulli basis.
    EulerBernoulli(EulerBernoulliBasis),
}

impl Basis {
    /// Builds `modes` modes of `theory` (full frequency equation for Timoshenko).
    pub fn new(
        link: &LinkProperties,
        theory: Theory,
        modes: usize,
        normalisation: Normalisation,
    ) -> Result<Self, BasisError> {
        Ok(match theory {
            Theory::Timoshenko => Basis::Timoshenko(TimoshenkoBasis::new(
                link,
                modes,
                FrequencyEquation::Full,
                normalisation,
            )?),
            Theory::EulerBernoulli => {
                Basis::EulerBernoulli(EulerBernoulliBasis::new(link, modes, normalisation)?)
            }
        })
    }

    /// The theory of this basis.
    pub fn theory(&self) -> Theory {
        match self {
            Basis::Timoshenko(_) => Theory::Timoshenko,
            Basis::EulerBernoulli(_) => Theory::EulerBernoulli,
        }
    }

    /// Frequency parameter `p_j` of mode `j` (from 1), `p² = ρAω²L⁴/(EI)`; NaN if out of range.
    pub fn p(&self, j: usize) -> f64 {
        match self {
            Basis::Timoshenko(b) => b.p(j),
            Basis::EulerBernoulli(b) => b.p(j),
        }
    }

    /// Natural frequency `ω_j` in rad/s; NaN if `j` is out of range.
    pub fn omega(&self, j: usize) -> f64 {
        match self {
            Basis::Timoshenko(b) => b.omega(j),
            Basis::EulerBernoulli(b) => b.omega(j),
        }
    }
}

impl ModeShapes for Basis {
    fn shape(&self, family: usize, mode: usize, deriv: u8, x: f64) -> f64 {
        match self {
            Basis::Timoshenko(b) => b.shape(family, mode, deriv, x),
            Basis::EulerBernoulli(b) => b.shape(family, mode, deriv, x),
        }
    }

    fn modes(&self) -> usize {
        match self {
            Basis::Timoshenko(b) => b.modes(),
            Basis::EulerBernoulli(b) => b.modes(),
        }
    }

    fn families(&self) -> usize {
        2
    }
}
