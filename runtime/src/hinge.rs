//! Circular flexure-hinge stiffness: Lobontiu, Paros–Weisbord, and the exact compliance
//! integrals, each a cross-check of the others.
//!
//! A circular notch hinge is a block of width `b` (out of plane) from which two circular
//! notches of radius `R` are cut, leaving a neck of thickness `t`. Along the hinge axis `x`
//! (origin at the neck) the local thickness is
//!
//! ```text
//! h(x) = t + 2R − 2√(R² − x²),   |x| ≤ R,
//! ```
//!
//! and Euler–Bernoulli bending and plain axial strain give the compliances
//!
//! ```text
//! Δα/M = 12/(E b) ∫ dx / h(x)³,     Δx/F = 1/(E b) ∫ dx / h(x),
//! ```
//!
//! over the notch. The stiffnesses are their reciprocals, `k_θ` in N·m/rad and `k_x` in N/m.
//!
//! Formulas offered (paper Appendix A, with the corrections of `docs/errata.md`):
//!
//! | method | `k_θ` | `k_x` | notch |
//! | --- | --- | --- | --- |
//! | [`CircularHinge::lobontiu`] | (A.1) | (A.2), bracket corrected | full only |
//! | [`CircularHinge::paros_weisbord`] | (A.3), β = t/(2R) | (A.3) | full or truncated |
//! | [`CircularHinge::paros_weisbord_simplified_k_theta`] | 2Ebt^{5/2}/(9πR^{1/2}) | — | full, thin limit |
//! | [`CircularHinge::exact`] | quadrature | quadrature | full or truncated |
//!
//! **Notch shapes.** [`Notch::Full`] is the whole semicircular notch, `|x| ≤ R`, so the block
//! is `t + 2R` thick and Paros–Weisbord's γ is `1 + β`. [`Notch::Truncated`] cuts the notch off
//! where the local thickness reaches the block height `H` (`t < H ≤ t + 2R`): the notch spans
//! `|x| ≤ √(R² − ((t + 2R − H)/2)²)` and γ = `H/(2R)`. The paper's Table 2 gives H = 3 mm with
//! R = 3 mm, t = 0.5 mm, which is less than `t + 2R` = 6.5 mm, so read literally it is a truncated
//! notch with γ = 0.5 and a 4.873 mm long notch; flexdyn's default is the full notch (see
//! `docs/errata.md`, Table 2).
//!
//! **Errata applied.** (A.2) as printed, `(1/Eb)[2(2r+t)/√(t(4r+t))·(atan√(1+4r/t) − π/2)]`,
//! is negative for every geometry; the bracket belongs before `− π/2`. (A.4) as printed,
//! β = (t/2)R, is dimensional; β = t/(2R).
//!
//! ```
//! use flexdyn_runtime::hinge::{CircularHinge, Notch};
//!
//! let hinge = CircularHinge::TABLE_2; // t = 0.5 mm, R = 3 mm, b = 3 mm, E = 71 GPa
//! let lobontiu = hinge.lobontiu()?;
//! let exact = hinge.exact(Notch::Full)?;
//! assert!((lobontiu.k_theta / exact.k_theta - 1.0).abs() < 1e-12);
//! assert!((exact.k_theta - 1.5713).abs() < 1e-4); // N·m/rad
//! # Ok::<(), flexdyn_runtime::hinge::HingeError>(())
//! ```

use std::f64::consts::PI;

/// Why a hinge stiffness could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HingeError {
    /// A geometric or material parameter is outside its valid range (or is not finite).
    #[error("hinge parameter {name} = {value} is invalid: it must be {range}")]
    InvalidParameter {
        /// The parameter's name as the paper writes it: `t`, `R`, `b`, `E` or `H`.
        name: &'static str,
        /// The offending value (SI units).
        value: f64,
        /// The valid range, in words, with the values it depends on.
        range: String,
    },
    /// The adaptive quadrature of an exact compliance integral did not reach its tolerance.
    #[error(
        "the exact {integral} compliance integral did not converge: after {intervals} \
         subintervals the error estimate is {error:e} relative (tolerance {tolerance:e}); \
         the notch is too thin for the quadrature (t/R = {thinness:e})"
    )]
    QuadratureDidNotConverge {
        /// Which integral: `rotational` (∫dx/h³) or `axial` (∫dx/h).
        integral: &'static str,
        /// Subintervals used when the budget ran out.
        intervals: usize,
        /// The relative error estimate reached.
        error: f64,
        /// The relative tolerance asked for.
        tolerance: f64,
        /// t/R of the hinge.
        thinness: f64,
    },
}

/// How much of the circular notch is cut: the whole semicircle, or only the part that fits in
/// a block of height `H`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Notch {
    /// The full semicircular notch, `|x| ≤ R`; the block is `t + 2R` thick, γ = 1 + β.
    Full,
    /// The notch truncated where the local thickness `h(x)` reaches the block height.
    Truncated {
        /// Block height `H` in metres, `t < H ≤ t + 2R`; γ = H/(2R).
        block_height: f64,
    },
}

/// A pair of stiffnesses of one hinge, as one formula gives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stiffness {
    /// Rotational stiffness `M/Δα`, N·m/rad.
    pub k_theta: f64,
    /// Axial stiffness `F/Δx`, N/m.
    pub k_x: f64,
}

/// Every formula's stiffness for one hinge and notch, for side-by-side reporting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HingeReport {
    /// Lobontiu (A.1, A.2 corrected); these formulas describe the full notch only.
    pub lobontiu: Stiffness,
    /// Paros–Weisbord (A.3) with the chosen notch's γ.
    pub paros_weisbord: Stiffness,
    /// Paros–Weisbord simplified `k_θ`, the thin-notch limit of the full notch.
    pub paros_weisbord_simplified_k_theta: f64,
    /// Exact compliance integrals by adaptive quadrature over the chosen notch.
    pub exact: Stiffness,
    /// Paros–Weisbord's γ for the chosen notch.
    pub gamma: f64,
    /// Length of the notch along the hinge axis, metres (2R for the full notch).
    pub notch_length: f64,
}

/// A circular-notch flexure hinge: neck thickness, notch radius, width and Young's modulus.
///
/// Fields are public so that a study can vary one of them; every method re-validates, so an
/// invalid value is reported as [`HingeError::InvalidParameter`], never a panic or a NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircularHinge {
    /// Neck (minimum) thickness `t`, metres, > 0.
    pub t: f64,
    /// Notch radius `R`, metres, > 0.
    pub radius: f64,
    /// Width `b` out of the plane of bending, metres, > 0.
    pub width: f64,
    /// Young's modulus `E`, pascals, > 0.
    pub modulus: f64,
}

/// Relative tolerance of the exact compliance integrals.
pub const EXACT_RELATIVE_TOLERANCE: f64 = 1e-13;

impl CircularHinge {
    /// The paper's Table 2 hinge: t = 0.5 mm, R = 3 mm, b = 3 mm, E = 7.1e10 Pa (aluminium).
    pub const TABLE_2: CircularHinge = CircularHinge {
        t: 0.5e-3,
        radius: 3e-3,
        width: 3e-3,
        modulus: 7.1e10,
    };

    /// Table 2's block height H = 3 mm, used only for [`Notch::Truncated`] (see the module
    /// docs: it is less than t + 2R, so it truncates the notch).
    pub const TABLE_2_BLOCK_HEIGHT: f64 = 3e-3;

    /// A validated hinge; each argument must be finite and positive.
    pub fn new(t: f64, radius: f64, width: f64, modulus: f64) -> Result<Self, HingeError> {
        let hinge = Self {
            t,
            radius,
            width,
            modulus,
        };
        hinge.validate()?;
        Ok(hinge)
    }

    /// Checks every parameter, naming the first one out of range.
    pub fn validate(&self) -> Result<(), HingeError> {
        positive("t", self.t)?;
        positive("R", self.radius)?;
        positive("b", self.width)?;
        positive("E", self.modulus)?;
        Ok(())
    }

    /// Paros–Weisbord's β = t/(2R) (docs/errata.md §A.4: not (t/2)R).
    pub fn beta(&self) -> f64 {
        self.t / (2.0 * self.radius)
    }

    /// Paros–Weisbord's γ for a notch: `1 + β` for the full notch, `H/(2R)` when truncated.
    pub fn gamma(&self, notch: Notch) -> Result<f64, HingeError> {
        self.validate()?;
        match notch {
            Notch::Full => Ok(1.0 + self.beta()),
            Notch::Truncated { block_height } => {
                self.check_block_height(block_height)?;
                Ok(block_height / (2.0 * self.radius))
            }
        }
    }

    /// Length of the notch along the hinge axis in metres: `2R` for the full notch,
    /// `2√(R² − ((t + 2R − H)/2)²)` when truncated at `H`.
    pub fn notch_length(&self, notch: Notch) -> Result<f64, HingeError> {
        let half = self.notch_half_angle(notch)?;
        Ok(2.0 * self.radius * half.sin())
    }

    /// Half-angle φ_H of the notch in the parametrisation `x = R sin φ`, where
    /// `h = t + 4R sin²(φ/2)`; π/2 for the full notch.
    fn notch_half_angle(&self, notch: Notch) -> Result<f64, HingeError> {
        self.validate()?;
        match notch {
            Notch::Full => Ok(PI / 2.0),
            Notch::Truncated { block_height } => {
                self.check_block_height(block_height)?;
                // 4R sin²(φ/2) = H − t, without the cancellation of acos near H = t.
                let s = ((block_height - self.t) / (4.0 * self.radius)).sqrt();
                Ok(2.0 * s.min(1.0).asin())
            }
        }
    }

    fn check_block_height(&self, h: f64) -> Result<(), HingeError> {
        let full = self.t + 2.0 * self.radius;
        if h.is_finite() && h > self.t && h <= full {
            Ok(())
        } else {
            Err(HingeError::InvalidParameter {
                name: "H",
                value: h,
                range: format!(
                    "finite with t < H ≤ t + 2R, here {:.4e} m < H ≤ {:.4e} m",
                    self.t, full
                ),
            })
        }
    }

    /// Lobontiu's closed forms (A.1) and (A.2) with the bracket corrected (`docs/errata.md` §A.2):
    ///
    /// ```text
    /// 1/k_θ = 24R / (E b t³ (2R+t)(4R+t)³)
    ///         · [t(4R+t)(6R²+4Rt+t²) + 6R(2R+t)²√(t(4R+t)) atan√(1+4R/t)]
    /// 1/k_x = (1/Eb) [2(2R+t)/√(t(4R+t)) · atan√(1+4R/t) − π/2]
    /// ```
    ///
    /// They are exact for the full notch (they equal the exact integrals).
    ///
    /// The bracket of `1/k_x` is evaluated as `(π/2) (u²/4) / ((1 + u/2 + s) s)
    /// + 2 (1 + u/2)/s · atan(u / (s + 1)²)` with `u = 4R/t`, `s = √(1 + u)`: the same value
    /// (`atan s = π/4 + atan((s − 1)/(s + 1))`, `s − 1 = u/(s + 1)`), without the cancellation
    /// of its two terms as `R/t → 0`, where the bracket is `u/2 + O(u²)` and the printed form
    /// lost every digit (`1/k_x = 0`, `k_x = inf`, at `R/t ≈ 1e-17`).
    pub fn lobontiu(&self) -> Result<Stiffness, HingeError> {
        self.validate()?;
        let (t, r, b, e) = (self.t, self.radius, self.width, self.modulus);
        let root = (t * (4.0 * r + t)).sqrt();
        let atan = (1.0 + 4.0 * r / t).sqrt().atan();
        let rot = 24.0 * r / (e * b * t.powi(3) * (2.0 * r + t) * (4.0 * r + t).powi(3))
            * (t * (4.0 * r + t) * (6.0 * r * r + 4.0 * r * t + t * t)
                + 6.0 * r * (2.0 * r + t).powi(2) * root * atan);
        let u = 4.0 * r / t;
        let s = (1.0 + u).sqrt();
        let half = 1.0 + 0.5 * u;
        let bracket = PI / 2.0 * (0.25 * u * u) / ((half + s) * s)
            + 2.0 * half / s * (u / ((s + 1.0) * (s + 1.0))).atan();
        let axial = bracket / (e * b);
        Ok(Stiffness {
            k_theta: 1.0 / rot,
            k_x: 1.0 / axial,
        })
    }

    /// Paros–Weisbord's full equations (A.3) with β = t/(2R) and the notch's γ:
    ///
    /// ```text
    /// Δα/M = 3/(2EbR²) · 1/(2β+β²) · { [(1+β)/γ² + (3+2β+β²)/(γ(2β+β²))] · s
    ///                                  + 6(1+β)/(2β+β²)^{3/2} · atan(√((2+β)/β) (γ−β)/s) }
    /// Δx/F = (1/Eb) [ −2 atan((γ−β)/s) + 2(1+β)/√(2β+β²) · atan(√((2+β)/β) (γ−β)/s) ]
    /// ```
    ///
    /// with `s = √(1 − (1+β−γ)²)`.
    pub fn paros_weisbord(&self, notch: Notch) -> Result<Stiffness, HingeError> {
        let gamma = self.gamma(notch)?;
        let beta = self.beta();
        let (r, b, e) = (self.radius, self.width, self.modulus);
        let q = 2.0 * beta + beta * beta;
        let c = 1.0 + beta - gamma;
        let s = ((1.0 - c) * (1.0 + c)).sqrt();
        let inner = ((2.0 + beta) / beta).sqrt() * (gamma - beta) / s;
        let rot = 3.0 / (2.0 * e * b * r * r) / q
            * (((1.0 + beta) / (gamma * gamma) + (3.0 + 2.0 * beta + beta * beta) / (gamma * q))
                * s
                + 6.0 * (1.0 + beta) / q.powf(1.5) * inner.atan());
        let axial = (-2.0 * ((gamma - beta) / s).atan()
            + 2.0 * (1.0 + beta) / q.sqrt() * inner.atan())
            / (e * b);
        Ok(Stiffness {
            k_theta: 1.0 / rot,
            k_x: 1.0 / axial,
        })
    }

    /// Paros–Weisbord's simplified rotational stiffness `k_θ = 2Ebt^{5/2}/(9πR^{1/2})`, the
    /// leading term of the full notch's `k_θ` as t/R → 0.
    pub fn paros_weisbord_simplified_k_theta(&self) -> Result<f64, HingeError> {
        self.validate()?;
        Ok(2.0 * self.modulus * self.width * self.t.powf(2.5) / (9.0 * PI * self.radius.sqrt()))
    }

    /// The exact compliance integrals `12/(Eb)∫dx/h³` and `1/(Eb)∫dx/h` over the notch, by
    /// adaptive Gauss–Kronrod quadrature to [`EXACT_RELATIVE_TOLERANCE`].
    ///
    /// The integrals are taken in `x = R sin φ`, where `h = t + 4R sin²(φ/2)` has no
    /// cancellation and the integrand is smooth up to the notch's end.
    pub fn exact(&self, notch: Notch) -> Result<Stiffness, HingeError> {
        let phi_h = self.notch_half_angle(notch)?;
        let (t, r) = (self.t, self.radius);
        let h = |phi: f64| {
            let s = (0.5 * phi).sin();
            t + 4.0 * r * s * s
        };
        let thinness = t / r;
        let fail = |integral: &'static str, q: Failure| HingeError::QuadratureDidNotConverge {
            integral,
            intervals: q.intervals,
            error: q.error,
            tolerance: EXACT_RELATIVE_TOLERANCE,
            thinness,
        };
        // The integrand's peak at φ = 0 has width about √(t/R): start with breakpoints at
        // that scale and let the adaptive refinement do the rest.
        let scale = thinness.sqrt();
        let rot = adaptive_gauss_kronrod(
            |phi| r * phi.cos() / h(phi).powi(3),
            0.0,
            phi_h,
            scale,
            EXACT_RELATIVE_TOLERANCE,
        )
        .map_err(|q| fail("rotational", q))?;
        let axial = adaptive_gauss_kronrod(
            |phi| r * phi.cos() / h(phi),
            0.0,
            phi_h,
            scale,
            EXACT_RELATIVE_TOLERANCE,
        )
        .map_err(|q| fail("axial", q))?;
        let eb = self.modulus * self.width;
        // Both integrands are even in x: twice the half-notch.
        Ok(Stiffness {
            k_theta: eb / (24.0 * rot),
            k_x: eb / (2.0 * axial),
        })
    }

    /// Every formula at once, for a table such as the paper's Table 2.
    pub fn report(&self, notch: Notch) -> Result<HingeReport, HingeError> {
        Ok(HingeReport {
            lobontiu: self.lobontiu()?,
            paros_weisbord: self.paros_weisbord(notch)?,
            paros_weisbord_simplified_k_theta: self.paros_weisbord_simplified_k_theta()?,
            exact: self.exact(notch)?,
            gamma: self.gamma(notch)?,
            notch_length: self.notch_length(notch)?,
        })
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), HingeError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(HingeError::InvalidParameter {
            name,
            value,
            range: "finite and > 0".into(),
        })
    }
}

/// Why [`adaptive_gauss_kronrod`] stopped short.
#[derive(Clone, Copy, Debug)]
struct Failure {
    intervals: usize,
    error: f64,
}

/// Kronrod nodes of the 15-point rule on [−1, 1] (non-negative half, descending), QUADPACK's
/// `qk15`; the odd positions 1, 3, 5 and the centre are the 7-point Gauss nodes.
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Weights of the 15-point Kronrod rule, matching [`XGK`].
const WGK: [f64; 8] = [
    0.022_935_322_010_529_225,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_18,
    0.140_653_259_715_525_92,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_83,
];
/// Weights of the embedded 7-point Gauss rule at `XGK[1]`, `XGK[3]`, `XGK[5]`, `XGK[7]`.
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// One Gauss–Kronrod 7/15 panel on [a, b]: (Kronrod value, |Kronrod − Gauss|).
fn gk15(f: &impl Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let hw = 0.5 * (b - a);
    let fc = f(c);
    let mut kronrod = WGK[7] * fc;
    let mut gauss = WG[3] * fc;
    for k in 0..7 {
        let dx = hw * XGK[k];
        let pair = f(c - dx) + f(c + dx);
        kronrod += WGK[k] * pair;
        if k % 2 == 1 {
            gauss += WG[k / 2] * pair;
        }
    }
    (kronrod * hw, ((kronrod - gauss) * hw).abs())
}

/// Globally adaptive Gauss–Kronrod 7/15 quadrature of `f` over [a, b]: the panel with the
/// largest error estimate is bisected until the summed estimate is below `rel_tol·|I|`.
///
/// `scale` places initial breakpoints at `a + (b − a)·scale·2^k`, for integrands whose
/// feature sits at `a` with relative width `scale`. The `|K − G|` estimate is pessimistic
/// (it bounds the 7-point rule's error), so the Kronrod value is usually far better than asked.
fn adaptive_gauss_kronrod(
    f: impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    scale: f64,
    rel_tol: f64,
) -> Result<f64, Failure> {
    const MAX_PANELS: usize = 4000;
    let mut cuts = vec![a];
    let mut w = scale.clamp(1e-300, 1.0) * (b - a);
    let mut interior = Vec::new();
    while w < 0.5 * (b - a) {
        interior.push(a + w);
        w *= 4.0;
    }
    cuts.extend(interior);
    cuts.push(b);
    let mut panels: Vec<(f64, f64, f64, f64)> = cuts
        .windows(2)
        .map(|p| {
            let (v, e) = gk15(&f, p[0], p[1]);
            (p[0], p[1], v, e)
        })
        .collect();
    loop {
        let total: f64 = panels.iter().map(|p| p.2).sum();
        let error: f64 = panels.iter().map(|p| p.3).sum();
        if error <= rel_tol * total.abs() {
            return Ok(total);
        }
        let rel = error / total.abs();
        if panels.len() >= MAX_PANELS || !total.is_finite() {
            return Err(Failure {
                intervals: panels.len(),
                error: rel,
            });
        }
        // Largest error first; ties resolved by position, so the result is deterministic.
        let worst = panels.iter().enumerate().fold(
            0,
            |best, (i, p)| if p.3 > panels[best].3 { i } else { best },
        );
        let (lo, hi, _, _) = panels[worst];
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            return Err(Failure {
                intervals: panels.len(),
                error: rel,
            });
        }
        let (v1, e1) = gk15(&f, lo, mid);
        let (v2, e2) = gk15(&f, mid, hi);
        panels[worst] = (lo, mid, v1, e1);
        panels.push((mid, hi, v2, e2));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Kronrod rule is exact to degree 22, the Gauss rule to degree 13: checks every
    /// tabulated digit that matters.
    #[test]
    fn gauss_kronrod_moments() {
        for k in 0..=22 {
            let exact = if k % 2 == 0 {
                2.0 / (k as f64 + 1.0)
            } else {
                0.0
            };
            let f = |x: f64| x.powi(k);
            let (kr, _) = gk15(&f, -1.0, 1.0);
            assert!((kr - exact).abs() < 2e-16, "Kronrod x^{k}: {kr} vs {exact}");
            if k <= 13 {
                let mut g = WG[3] * f(0.0);
                for j in 0..3 {
                    let x = XGK[2 * j + 1];
                    g += WG[j] * (f(x) + f(-x));
                }
                assert!((g - exact).abs() < 2e-16, "Gauss x^{k}: {g} vs {exact}");
            }
        }
    }

    #[test]
    fn adaptive_reaches_known_integrals() {
        let check = |f: &dyn Fn(f64) -> f64, a: f64, b: f64, exact: f64| {
            let v = adaptive_gauss_kronrod(f, a, b, 1.0, 1e-13).expect("converges");
            assert!(((v - exact) / exact).abs() < 1e-14, "{v} vs {exact}");
        };
        check(&|x| x.exp(), 0.0, 1.0, 1f64.exp() - 1.0);
        check(&|x| 1.0 / (1e-6 + x * x), -1.0, 1.0, 2e3 * (1e3f64).atan());
        check(&|x| x.sqrt(), 0.0, 1.0, 2.0 / 3.0);
    }
}
