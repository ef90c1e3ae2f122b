//! The clamped–clamped Timoshenko basis.
//!
//! # Derivation (docs/errata.md §3.14, 3.15, B.5, B.6)
//!
//! With `ξ = x/L`, solutions `e^{κξ}` of (B.1) satisfy
//! `κ⁴ + p²(r² + b²)κ² − p²(1 − p²r²b²) = 0`, so `κ = p·s1` or `κ = i·p·s2` with
//! `s1,2² = ∓(r²+b²)/2 + ½√((r²−b²)² + 4/p²)` (B.5 corrected). The second equation of (B.1)
//! gives `ψ′ = φ″ + (p²b²/L²)φ`, hence the `C_i` of docs/errata.md §3.14: `cosh ↦ (p/L)λ1 sinh`,
//! `sinh ↦ (p/L)λ1 cosh`, `cos ↦ −(p/L)λ2 sin`, `sin ↦ (p/L)λ2 cos` with
//! `λ1 = (s1² + b²)/s1`, `λ2 = (s2² − b²)/s2`.
//!
//! Writing `μ = s1²` (negative above the cut-off `p²b²r² > 1`), `ch = cosh(p s1 ξ)` and
//! `sh = sinh(p s1 ξ)/s1` (both real and analytic in `μ`, continued to `cos`, `sin/|s1|`), the
//! clamped–clamped conditions `φ(0) = ψ(0) = φ(L) = ψ(L) = 0` reduce to
//!
//! ```text
//! ch(1)·cos(p s2) − 1 + sh(1)·sin(p s2)·[μλ2² − (μ + b²)²] / (2λ2(μ + b²)) = 0,
//! ```
//!
//! using only `ch² − μ sh² = 1`. It is real, has no poles (`μ + b² > 0` and `λ2 > 0` for every
//! `p > 0`), is continuous through the cut-off, and equals the full equation of
//! `docs/errata.md` §3.15 (and,
//! with the truncated wave numbers `s1,2² = ∓(r²+b²)/2 + ½√((r²+b²)² + 4/p²)`, the paper's
//! printed (3.15)). Below the cut-off it is divided by `cosh(p s1)` so that it stays of order
//! one.
//!
//! Shapes are formed from the null vector of the 4×4 boundary-condition matrix in a
//! well-conditioned basis: `{e^{−κx}, e^{κ(x−L)}, cos, sin}` when `p s1 ≥ 1` (no `cosh − sinh`
//! cancellation at high modes), and `{ch, μ·sh, cos, sin}` near and above the cut-off.

use nalgebra::Matrix4;

use super::roots::scan;
use super::shape::{Combo, Pair, cosh_sinhc, first_lobe_sign, integral_of_square, max_abs};
use super::{BasisError, FrequencyEquation, LinkProperties, Normalisation};
use crate::dynamics::ModeShapes;

/// Wave numbers and coefficients at one frequency parameter.
#[derive(Clone, Copy, Debug)]
struct Wave {
    /// `μ = s1²`, negative above the cut-off.
    mu: f64,
    /// `c = p·s2`.
    c: f64,
    /// `λ2 = (s2² − b²)/s2`.
    lam2: f64,
    /// `μ + b²` (always positive).
    mub: f64,
}

/// The wave numbers of (B.5) (corrected) or of the truncated model, computed without
/// cancellation.
fn wave(p: f64, r2: f64, b2: f64, eq: FrequencyEquation) -> Wave {
    let ip2 = 1.0 / (p * p);
    let (mu, s2sq, mub, s2mb) = match eq {
        FrequencyEquation::Full => {
            let d = r2 - b2;
            let disc = (d * d + 4.0 * ip2).sqrt();
            let mu = 2.0 * (ip2 - r2 * b2) / (disc + r2 + b2);
            let s2sq = 0.5 * (r2 + b2 + disc);
            // μ + b² = ½(disc − (r² − b²)), s2² − b² = ½(disc + (r² − b²)).
            let (mub, s2mb) = if d > 0.0 {
                (2.0 * ip2 / (disc + d), 0.5 * (disc + d))
            } else {
                (0.5 * (disc - d), 2.0 * ip2 / (disc - d))
            };
            (mu, s2sq, mub, s2mb)
        }
        FrequencyEquation::Truncated => {
            let sum = r2 + b2;
            let disc = (sum * sum + 4.0 * ip2).sqrt();
            let mu = 2.0 * ip2 / (disc + sum);
            let s2sq = 0.5 * (sum + disc);
            let d = r2 - b2;
            // s2² − b² = ½(disc + r² − b²); for r² < b², (disc² − (b²−r²)²) = 4r²b² + 4/p².
            let s2mb = if d >= 0.0 {
                0.5 * (disc + d)
            } else {
                2.0 * (r2 * b2 + ip2) / (disc - d)
            };
            (mu, s2sq, mu + b2, s2mb)
        }
    };
    let s2 = s2sq.sqrt();
    Wave {
        mu,
        c: p * s2,
        lam2: s2mb / s2,
        mub,
    }
}

/// The clamped–clamped frequency function (see the module doc): zero exactly at the roots,
/// real and continuous for every `p > 0`.
fn frequency_function(p: f64, r2: f64, b2: f64, eq: FrequencyEquation) -> f64 {
    let w = wave(p, r2, b2, eq);
    let coef = (w.mu * w.lam2 * w.lam2 - w.mub * w.mub) / (2.0 * w.lam2 * w.mub);
    let (sc, cc) = w.c.sin_cos();
    let z = p * p * w.mu;
    if z > 1.0 {
        // Divided by cosh(a), a = p·s1 > 1.
        let a = z.sqrt();
        let sech = 1.0 / a.cosh();
        let sh_over_ch = p * a.tanh() / a;
        cc - sech + sh_over_ch * sc * coef
    } else if z > 0.0 {
        let (ch, shc) = cosh_sinhc(z);
        cc - 1.0 / ch + p * shc / ch * sc * coef
    } else {
        let (ch, shc) = cosh_sinhc(z);
        ch * cc - 1.0 + p * shc * sc * coef
    }
}

/// The oscillation phases over the link: `p s2` and, above the cut-off, `p |s1|`.
fn phases(p: f64, r2: f64, b2: f64, eq: FrequencyEquation) -> [f64; 2] {
    let w = wave(p, r2, b2, eq);
    let second = if w.mu < 0.0 { p * (-w.mu).sqrt() } else { 0.0 };
    [w.c, second]
}

/// The first `count` roots `p_j` of the clamped–clamped Timoshenko frequency equation, in
/// increasing order, without gaps (also above the second-spectrum cut-off).
pub fn timoshenko_p_roots(
    link: &LinkProperties,
    count: usize,
    equation: FrequencyEquation,
) -> Result<Vec<f64>, BasisError> {
    link.validate()?;
    if count == 0 {
        return Err(BasisError::InvalidModeCount { requested: count });
    }
    let (r2, b2) = (link.r2(), link.b2());
    let f = |p: f64| frequency_function(p, r2, b2, equation);
    let ph = |p: f64| phases(p, r2, b2, equation);
    let s = scan(&f, &ph, count, 1e-3, 20_000 + 5_000 * count);
    if s.roots.len() < count {
        return Err(BasisError::RootsNotFound {
            found: s.roots.len(),
            requested: count,
            p_max: s.stopped_at,
        });
    }
    Ok(s.roots)
}

/// Relative frequency shift of the paper's truncated equation (3.15) against the full theory,
/// `(ω_truncated − ω_full)/ω_full`, for modes `1..=count` (the table of `docs/errata.md` §3.15).
pub fn truncation_shift(link: &LinkProperties, count: usize) -> Result<Vec<f64>, BasisError> {
    let full = timoshenko_p_roots(link, count, FrequencyEquation::Full)?;
    let truncated = timoshenko_p_roots(link, count, FrequencyEquation::Truncated)?;
    Ok(full
        .iter()
        .zip(&truncated)
        .map(|(f, t)| (t - f) / f)
        .collect())
}

/// `φ` and `ψ` of the mode at root `p`, unnormalised.
fn raw_mode(p: f64, link: &LinkProperties, eq: FrequencyEquation) -> Option<(Combo, Combo)> {
    let len = link.length;
    let q = p / len;
    let w = wave(p, link.r2(), link.b2(), eq);
    let (sc, cc) = w.c.sin_cos();
    let (lam2, mub, mu) = (w.lam2, w.mub, w.mu);
    let z = p * p * mu;
    let exponential = z >= 1.0;
    let mut m = Matrix4::<f64>::zeros();
    let (col0, col1, lam1) = if exponential {
        let a = z.sqrt();
        let lam1 = mub / mu.sqrt();
        let ea = (-a).exp();
        (
            [1.0, -lam1, ea, -lam1 * ea],
            [ea, lam1 * ea, 1.0, lam1],
            lam1,
        )
    } else {
        let (ch1, shc) = cosh_sinhc(z);
        let sh1 = p * shc;
        (
            [1.0, 0.0, ch1, mub * sh1],
            [0.0, mub, mu * sh1, mub * ch1],
            0.0,
        )
    };
    let cols = [
        col0,
        col1,
        [1.0, 0.0, cc, -lam2 * sc],
        [0.0, lam2, sc, lam2 * cc],
    ];
    let mut col_scale = [1.0; 4];
    for (j, col) in cols.iter().enumerate() {
        let mx = col.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        col_scale[j] = 1.0 / mx;
        for i in 0..4 {
            m[(i, j)] = col[i] * col_scale[j];
        }
    }
    for i in 0..4 {
        let mx = (0..4).fold(0.0f64, |a, j| a.max(m[(i, j)].abs()));
        if mx > 0.0 {
            for j in 0..4 {
                m[(i, j)] /= mx;
            }
        }
    }
    let svd = m.svd(false, true);
    let vt = svd.v_t?;
    let imin = (0..4).min_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]))?;
    let x: [f64; 4] = std::array::from_fn(|j| vt[(imin, j)] * col_scale[j]);
    let k = w.c / len;
    let (phi, psi) = if exponential {
        let pair = Pair::Exponential {
            kappa: z.sqrt() / len,
            length: len,
        };
        (
            Combo { pair, k, coef: x },
            Combo {
                pair,
                k,
                coef: [
                    -q * lam1 * x[0],
                    q * lam1 * x[1],
                    q * lam2 * x[3],
                    -q * lam2 * x[2],
                ],
            },
        )
    } else {
        let pair = Pair::General {
            k2: z / (len * len),
            q,
        };
        (
            Combo {
                pair,
                k,
                coef: [x[0], mu * x[1], x[2], x[3]],
            },
            Combo {
                pair,
                k,
                coef: [
                    q * mub * x[1],
                    q * mub * x[0],
                    q * lam2 * x[3],
                    -q * lam2 * x[2],
                ],
            },
        )
    };
    Some((phi, psi))
}

/// Clamped–clamped Timoshenko mode shapes `φ_j` (family 0, dimensionless) and `ψ_j` (family 1,
/// 1/m) with their natural frequencies; see the module documentation for the equations.
#[derive(Clone, Debug, PartialEq)]
pub struct TimoshenkoBasis {
    link: LinkProperties,
    equation: FrequencyEquation,
    normalisation: Normalisation,
    p: Vec<f64>,
    phi: Vec<Combo>,
    psi: Vec<Combo>,
}

impl TimoshenkoBasis {
    /// Finds the first `modes` roots of `equation` and forms their shapes, scaled by
    /// `normalisation` (first lobe of `φ` positive).
    pub fn new(
        link: &LinkProperties,
        modes: usize,
        equation: FrequencyEquation,
        normalisation: Normalisation,
    ) -> Result<Self, BasisError> {
        let p = timoshenko_p_roots(link, modes, equation)?;
        let len = link.length;
        let mut phi = Vec::with_capacity(modes);
        let mut psi = Vec::with_capacity(modes);
        for (j, &pj) in p.iter().enumerate() {
            let fail = |reason: &str| BasisError::ShapeFailed {
                mode: j + 1,
                p: pj,
                reason: reason.to_string(),
            };
            let (f, g) = raw_mode(pj, link, equation)
                .ok_or_else(|| fail("the boundary-condition matrix has no null vector"))?;
            let (_, mx) = max_abs(&f, len);
            if !(mx.is_finite() && mx > 0.0) {
                return Err(fail("the transverse shape vanishes identically"));
            }
            let sign = first_lobe_sign(&f, len, mx);
            let factor = match normalisation {
                Normalisation::MaxPhi => sign / mx,
                Normalisation::Mass => {
                    let m = link.rho_a() * integral_of_square(&f, len)
                        + link.rho_i() * integral_of_square(&g, len);
                    sign / m.sqrt()
                }
            };
            let (f, g) = (f.scaled(factor), g.scaled(factor));
            // A spurious root would leave the clamped conditions unmet.
            let (_, fmax) = max_abs(&f, len);
            let (_, gmax) = max_abs(&g, len);
            let bc = [f.eval(0, 0.0) / fmax, f.eval(0, len) / fmax]
                .into_iter()
                .chain([g.eval(0, 0.0) / gmax, g.eval(0, len) / gmax])
                .fold(0.0f64, |a, v| a.max(v.abs()));
            if bc.is_nan() || bc >= 1e-8 {
                return Err(fail(&format!(
                    "the clamped boundary conditions are met only to {bc:e}"
                )));
            }
            phi.push(f);
            psi.push(g);
        }
        Ok(Self {
            link: *link,
            equation,
            normalisation,
            p,
            phi,
            psi,
        })
    }

    /// The link the basis was built for.
    pub fn link(&self) -> &LinkProperties {
        &self.link
    }

    /// The frequency equation solved.
    pub fn equation(&self) -> FrequencyEquation {
        self.equation
    }

    /// The normalisation applied.
    pub fn normalisation(&self) -> Normalisation {
        self.normalisation
    }

    /// Frequency parameter `p_j` (`p² = ρAω²L⁴/(EI)`) of mode `j` (from 1); NaN if out of range.
    pub fn p(&self, j: usize) -> f64 {
        j.checked_sub(1)
            .and_then(|i| self.p.get(i))
            .copied()
            .unwrap_or(f64::NAN)
    }

    /// Natural frequency `ω_j`, rad/s; NaN if `j` is out of range.
    pub fn omega(&self, j: usize) -> f64 {
        self.link.omega_from_p(self.p(j))
    }

    /// Whether mode `j` lies above the second-spectrum cut-off `ω² = KAG/(ρI)`.
    pub fn above_cutoff(&self, j: usize) -> bool {
        self.omega(j) > self.link.cutoff_omega()
    }

    /// `φ_j^{(deriv)}(x)`; NaN if `j` is out of range.
    pub fn phi(&self, j: usize, deriv: u8, x: f64) -> f64 {
        self.shape(0, j, deriv, x)
    }

    /// `ψ_j^{(deriv)}(x)`, in 1/m per x-derivative order; NaN if `j` is out of range.
    pub fn psi(&self, j: usize, deriv: u8, x: f64) -> f64 {
        self.shape(1, j, deriv, x)
    }
}

impl ModeShapes for TimoshenkoBasis {
    /// Family 0 is `φ`, family 1 is `ψ`; an out-of-range family or mode gives NaN (which
    /// [`crate::quadrature::modal_integral`] never asks for: it validates first).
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
        self.p.len()
    }

    fn families(&self) -> usize {
        2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wave_numbers_satisfy_the_dispersion_relation() {
        // κ⁴ + p²(r²+b²)κ² − p²(1 − p²r²b²) = 0 at κ² = p²μ and κ² = −p²s2².
        let (r2, b2) = (2.72e-4, 8.96e-3);
        for p in [1.0, 30.0, 500.0, 700.0, 5000.0] {
            let w = wave(p, r2, b2, FrequencyEquation::Full);
            let s2sq = (w.c / p).powi(2);
            for k2 in [p * p * w.mu, -p * p * s2sq] {
                let res = k2 * k2 + p * p * (r2 + b2) * k2 - p * p * (1.0 - p * p * r2 * b2);
                let scale = k2 * k2 + p * p;
                assert!(res.abs() < 1e-12 * scale, "p = {p}: {res}");
            }
            assert!((w.mub - (w.mu + b2)).abs() < 1e-12 * w.mub.abs().max(b2));
            assert!((w.lam2 - (s2sq - b2) / s2sq.sqrt()).abs() < 1e-12 * w.lam2);
        }
    }
}
