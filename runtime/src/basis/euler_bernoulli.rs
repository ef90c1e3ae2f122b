//! The clamped–clamped Euler–Bernoulli basis.
//!
//! `β_jL = λ_j` are the roots of `cos λ cosh λ = 1`, solved as `cos λ − sech λ = 0` by Brent's
//! method in `[(2j+1)π/2 − π/4, (2j+1)π/2 + π/4]`, which holds exactly one root (there
//! `|cos λ| ≥ 1/√2 > sech λ` at both ends).
//!
//! The textbook shape `cosh βx − cos βx − σ(sinh βx − sin βx)`, `σ = (cosh λ − cos λ)/(sinh λ −
//! sin λ)`, loses every digit beyond `j ≈ 10` (it subtracts numbers of size `e^λ`). It is
//! evaluated instead in the exponentially scaled form
//!
//! ```text
//! φ = ½(1+σ)·e^{−βx} + E·e^{β(x−L)} − cos βx + σ sin βx,
//! E = ½(1−σ)e^λ = (cos λ − sin λ − e^{−λ}) / (1 − e^{−2λ} − 2e^{−λ} sin λ),  σ = 1 − 2E e^{−λ},
//! ```
//!
//! in which every term is bounded on `[0, L]`.

use super::roots::brent;
use super::shape::{Combo, Pair, first_lobe_sign, integral_of_square, max_abs};
use super::{BasisError, LinkProperties, Normalisation};
use crate::dynamics::ModeShapes;

/// `β_jL` for `j = 1..=count`: 4.730040744862704, 7.853204624095838, 10.99560783800167, …
pub fn euler_bernoulli_beta_l(count: usize) -> Vec<f64> {
    let f = |l: f64| l.cos() - 2.0 * (-l).exp() / (1.0 + (-2.0 * l).exp());
    (1..=count)
        .map(|j| {
            let centre = (2 * j + 1) as f64 * std::f64::consts::FRAC_PI_2;
            let (a, b) = (
                centre - std::f64::consts::FRAC_PI_4,
                centre + std::f64::consts::FRAC_PI_4,
            );
            brent(&f, a, b, f(a), f(b))
        })
        .collect()
}

/// Clamped–clamped Euler–Bernoulli mode shapes: family 0 is `φ_j`, family 1 is `ψ_j = φ_j′`
/// (1/m), so that the basis also drives models written with a section rotation.
#[derive(Clone, Debug, PartialEq)]
pub struct EulerBernoulliBasis {
    link: LinkProperties,
    normalisation: Normalisation,
    beta_l: Vec<f64>,
    phi: Vec<Combo>,
    psi: Vec<Combo>,
}

impl EulerBernoulliBasis {
    /// Forms the first `modes` shapes, scaled by `normalisation` (`max|φ| = 1`, or
    /// `ρA∫φ² = 1`), first lobe of `φ` positive. Every parameter is validated although only
    /// `L, E, I, A, ρ` enter.
    pub fn new(
        link: &LinkProperties,
        modes: usize,
        normalisation: Normalisation,
    ) -> Result<Self, BasisError> {
        link.validate()?;
        if modes == 0 {
            return Err(BasisError::InvalidModeCount { requested: modes });
        }
        let len = link.length;
        let beta_l = euler_bernoulli_beta_l(modes);
        let mut phi = Vec::with_capacity(modes);
        for (j, &l) in beta_l.iter().enumerate() {
            let el = (-l).exp();
            let (sl, cl) = l.sin_cos();
            let e = (cl - sl - el) / (1.0 - el * el - 2.0 * el * sl);
            let sigma = 1.0 - 2.0 * e * el;
            let raw = Combo {
                pair: Pair::Exponential {
                    kappa: l / len,
                    length: len,
                },
                k: l / len,
                coef: [0.5 * (1.0 + sigma), e, -1.0, sigma],
            };
            let (_, mx) = max_abs(&raw, len);
            if !(mx.is_finite() && mx > 0.0) {
                return Err(BasisError::ShapeFailed {
                    mode: j + 1,
                    p: l * l,
                    reason: "the shape vanishes identically".into(),
                });
            }
            let sign = first_lobe_sign(&raw, len, mx);
            let factor = match normalisation {
                Normalisation::MaxPhi => sign / mx,
                Normalisation::Mass => sign / (link.rho_a() * integral_of_square(&raw, len)).sqrt(),
            };
            phi.push(raw.scaled(factor));
        }
        let psi = phi.iter().map(Combo::derivative).collect();
        Ok(Self {
            link: *link,
            normalisation,
            beta_l,
            phi,
            psi,
        })
    }

    /// The link the basis was built for.
    pub fn link(&self) -> &LinkProperties {
        &self.link
    }

    /// The normalisation applied.
    pub fn normalisation(&self) -> Normalisation {
        self.normalisation
    }

    /// `β_jL` of mode `j` (from 1); NaN if out of range.
    pub fn beta_l(&self, j: usize) -> f64 {
        j.checked_sub(1)
            .and_then(|i| self.beta_l.get(i))
            .copied()
            .unwrap_or(f64::NAN)
    }

    /// Frequency parameter `p_j = (β_jL)²`; NaN if out of range.
    pub fn p(&self, j: usize) -> f64 {
        self.beta_l(j).powi(2)
    }

    /// Natural frequency `ω_j = (β_jL)²√(EI/(ρA))/L²`, rad/s; NaN if out of range.
    pub fn omega(&self, j: usize) -> f64 {
        self.link.omega_from_p(self.p(j))
    }

    /// `φ_j^{(deriv)}(x)`; NaN if `j` is out of range.
    pub fn phi(&self, j: usize, deriv: u8, x: f64) -> f64 {
        self.shape(0, j, deriv, x)
    }
}

impl ModeShapes for EulerBernoulliBasis {
    /// Family 0 is `φ`, family 1 is `ψ = φ′`; an out-of-range family or mode gives NaN.
    fn shape(&self, family: usize, mode: usize, deriv: u8, x: f64) -> f64 {
        let set = match family {
            0 => &self.phi,
            1 => &self.psi,
            _ => return f64::NAN,
        };
        mode.checked_sub(1)
            .and_then(|i| set.get(i))
            .map_or(f64::NAN, |c| c.eval(deriv, x))
    }

    fn modes(&self) -> usize {
        self.beta_l.len()
    }

    fn families(&self) -> usize {
        2
    }
}
