//! Closed-form evaluation, at any derivative order, of a combination of the four elementary
//! solutions of a clamped–clamped beam: a hyperbolic (or, above the Timoshenko cut-off,
//! second trigonometric) pair and a trigonometric pair.

use crate::quadrature::GaussLegendre;

/// The first pair of elementary solutions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Pair {
    /// `e^{−κx}` and `e^{κ(x−L)}`, `κ > 0`: both bounded by 1 on `[0, L]`, so the shape never
    /// forms the catastrophic difference `cosh − sinh` of the textbook form.
    Exponential {
        /// Decay rate κ, 1/m.
        kappa: f64,
        /// Interval length L, m.
        length: f64,
    },
    /// Generalised `ch(x) = C(k2·x²)` and `sh(x) = q·x·S(k2·x²)` with `C(z) = cosh √z`,
    /// `S(z) = sinh √z / √z` (continued to `cos`, `sin(√−z)/√−z` for `z < 0`). They satisfy
    /// `ch′ = (k2/q)·sh`, `sh′ = q·ch`, and are continuous through `k2 = 0` (the cut-off).
    General {
        /// Signed squared wave number, 1/m².
        k2: f64,
        /// Scale `q = p/L`, 1/m.
        q: f64,
    },
}

/// `Σ coef[i]·f_i(x)` over `{pair.0, pair.1, cos kx, sin kx}`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Combo {
    pub pair: Pair,
    /// Trigonometric wave number, 1/m.
    pub k: f64,
    pub coef: [f64; 4],
}

/// `(C(z), S(z))`: `(cosh √z, sinh √z / √z)` for `z ≥ 0`, `(cos √−z, sin √−z / √−z)` for `z < 0`.
pub(crate) fn cosh_sinhc(z: f64) -> (f64, f64) {
    if z.abs() < 1e-3 {
        let c = 1.0 + z / 2.0 * (1.0 + z / 12.0 * (1.0 + z / 30.0 * (1.0 + z / 56.0)));
        let s = 1.0 + z / 6.0 * (1.0 + z / 20.0 * (1.0 + z / 42.0 * (1.0 + z / 72.0)));
        (c, s)
    } else if z > 0.0 {
        let r = z.sqrt();
        (r.cosh(), r.sinh() / r)
    } else {
        let r = (-z).sqrt();
        (r.cos(), r.sin() / r)
    }
}

impl Combo {
    /// The `deriv`-th derivative at `x`.
    pub fn eval(&self, deriv: u8, x: f64) -> f64 {
        let [c1, c2, c3, c4] = self.coef;
        let n = i32::from(deriv);
        let hyp = match self.pair {
            Pair::Exponential { kappa, length } => {
                let e1 = (-kappa * x).exp();
                let e2 = (kappa * (x - length)).exp();
                let sign = if deriv % 2 == 1 { -1.0 } else { 1.0 };
                kappa.powi(n) * (c1 * sign * e1 + c2 * e2)
            }
            Pair::General { k2, q } => {
                let (ch, shc) = cosh_sinhc(k2 * x * x);
                let sh = q * x * shc;
                let k2m = k2.powi(n / 2);
                if deriv % 2 == 0 {
                    k2m * (c1 * ch + c2 * sh)
                } else {
                    k2m * (c1 * (k2 / q) * sh + c2 * q * ch)
                }
            }
        };
        let (s, c) = (self.k * x).sin_cos();
        let trig = match deriv % 4 {
            0 => c3 * c + c4 * s,
            1 => -c3 * s + c4 * c,
            2 => -c3 * c - c4 * s,
            _ => c3 * s - c4 * c,
        };
        hyp + self.k.powi(n) * trig
    }

    /// The same combination with every coefficient multiplied by `factor`.
    pub fn scaled(mut self, factor: f64) -> Self {
        for c in &mut self.coef {
            *c *= factor;
        }
        self
    }

    /// The combination's derivative as a combination of the same functions (used for the
    /// Euler–Bernoulli `ψ = φ′`).
    pub fn derivative(&self) -> Self {
        let [c1, c2, c3, c4] = self.coef;
        let k = self.k;
        let (h1, h2) = match self.pair {
            Pair::Exponential { kappa, .. } => (-kappa * c1, kappa * c2),
            Pair::General { k2, q } => (q * c2, (k2 / q) * c1),
        };
        Combo {
            pair: self.pair,
            k,
            coef: [h1, h2, k * c4, -k * c3],
        }
    }
}

/// Largest oscillation or decay phase of a mode over the link, radians: sizes sampling and
/// quadrature panels.
pub(crate) fn phase(c: &Combo, length: f64) -> f64 {
    let hyp = match c.pair {
        Pair::Exponential { kappa, .. } => kappa * length,
        Pair::General { k2, .. } => k2.abs().sqrt() * length,
    };
    hyp.max(c.k * length)
}

/// Where `|φ|` is largest on `[0, L]` and its value there: sampled every `π/16` of phase,
/// then every sampled local maximum within 2 % of the best is refined by Brent on `φ′` (two
/// lobes of nearly equal height can be ranked wrongly by the samples alone).
pub(crate) fn max_abs(phi: &Combo, length: f64) -> (f64, f64) {
    let samples = ((phase(phi, length) * 16.0 / std::f64::consts::PI).ceil() as usize).max(32);
    let h = length / samples as f64;
    let values: Vec<f64> = (0..=samples)
        .map(|i| phi.eval(0, i as f64 * h).abs())
        .collect();
    let top = values.iter().fold(0.0f64, |a, &v| a.max(v));
    let mut best = (0.0, 0.0f64);
    let d = |x: f64| phi.eval(1, x);
    for i in 0..=samples {
        let v = values[i];
        let left = if i > 0 { values[i - 1] } else { 0.0 };
        let right = if i < samples { values[i + 1] } else { 0.0 };
        if v < 0.98 * top || v < left || v < right {
            continue;
        }
        let x = i as f64 * h;
        if v > best.1 {
            best = (x, v);
        }
        let (lo, hi) = ((x - h).max(0.0), (x + h).min(length));
        let (dlo, dhi) = (d(lo), d(hi));
        if (dlo > 0.0) != (dhi > 0.0) {
            let xr = super::roots::brent(&d, lo, hi, dlo, dhi);
            let vr = phi.eval(0, xr).abs();
            if vr > best.1 {
                best = (xr, vr);
            }
        }
    }
    best
}

/// The sign of the first lobe of `φ`: the sign of the first sample, from `x = 0`, where
/// `|φ|` exceeds a thousandth of its maximum.
pub(crate) fn first_lobe_sign(phi: &Combo, length: f64, max: f64) -> f64 {
    let samples = ((phase(phi, length) * 16.0 / std::f64::consts::PI).ceil() as usize).max(32);
    let h = length / samples as f64;
    for i in 1..=samples {
        let v = phi.eval(0, i as f64 * h);
        if v.abs() > 1e-3 * max {
            return v.signum();
        }
    }
    1.0
}

/// `∫₀^L f(x)² dx` for a combination, by composite Gauss–Legendre with panels sized to its phase.
pub(crate) fn integral_of_square(f: &Combo, length: f64) -> f64 {
    let rule = GaussLegendre::cached(20);
    let panels = ((2.0 * phase(f, length) / 8.0).ceil() as usize).max(1);
    rule.integrate_composite(
        |x| {
            let v = f.eval(0, x);
            v * v
        },
        0.0,
        length,
        panels,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central finite difference of order 1 checks every derivative order against the next.
    fn check_derivatives(c: &Combo, x: f64) {
        let h = 1e-6;
        for d in 0..6u8 {
            let fd = (c.eval(d, x + h) - c.eval(d, x - h)) / (2.0 * h);
            let exact = c.eval(d + 1, x);
            let scale = c.eval(d + 1, x).abs().max(c.eval(d, x).abs()) + 1.0;
            assert!(
                (fd - exact).abs() < 1e-6 * scale,
                "deriv {d} at {x}: fd {fd} vs {exact}"
            );
        }
    }

    #[test]
    fn derivatives_are_consistent_for_every_pair_kind() {
        let combos = [
            Combo {
                pair: Pair::Exponential {
                    kappa: 3.0,
                    length: 1.0,
                },
                k: 2.5,
                coef: [0.3, -0.7, 1.1, 0.4],
            },
            Combo {
                pair: Pair::General { k2: 4.0, q: 2.0 },
                k: 1.5,
                coef: [0.3, -0.7, 1.1, 0.4],
            },
            Combo {
                pair: Pair::General { k2: -4.0, q: 2.0 },
                k: 1.5,
                coef: [0.3, -0.7, 1.1, 0.4],
            },
            Combo {
                pair: Pair::General { k2: 1e-5, q: 2.0 },
                k: 1.5,
                coef: [0.3, -0.7, 1.1, 0.4],
            },
        ];
        for c in &combos {
            for x in [0.1, 0.45, 0.9] {
                check_derivatives(c, x);
            }
            // derivative() agrees with eval(d+1).
            let dc = c.derivative();
            for x in [0.2, 0.7] {
                for d in 0..4u8 {
                    let a = dc.eval(d, x);
                    let b = c.eval(d + 1, x);
                    assert!((a - b).abs() < 1e-12 * (1.0 + b.abs()));
                }
            }
        }
    }

    #[test]
    fn cosh_sinhc_is_continuous_at_the_series_switch() {
        for z in [-1e-3, 1e-3] {
            let (c0, s0) = cosh_sinhc(z * (1.0 - 1e-12));
            let (c1, s1) = cosh_sinhc(z * (1.0 + 1e-12));
            assert!((c0 - c1).abs() < 1e-14 && (s0 - s1).abs() < 1e-14);
        }
    }
}
