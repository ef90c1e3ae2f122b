//! Gauss–Legendre quadrature and the modal integrals of generated models.
//!
//! Rules of any order are computed by Newton's method on the Legendre polynomial (nodes to full
//! double precision); orders up to [`MAX_CACHED_ORDER`] are computed once and cached. Mode
//! shapes oscillate, so modal integrals use a composite rule: the interval is cut into panels
//! short enough that each carries a bounded phase of the integrand (see [`modal_panels`]).
//!
//! ```
//! use flexdyn_runtime::quadrature::GaussLegendre;
//! let rule = GaussLegendre::new(3).unwrap();
//! // Exact for polynomials up to degree 2·3 − 1 = 5.
//! let v = rule.integrate(|x| x.powi(5) + x * x, 0.0, 1.0);
//! assert!((v - (1.0 / 6.0 + 1.0 / 3.0)).abs() < 1e-15);
//! ```

use std::sync::OnceLock;

use crate::dynamics::ModeShapes;

/// One factor of a modal integrand: the `deriv`-th x-derivative of shape `mode` of `family`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Factor {
    /// The basis family, in the model's declaration order (0 = φ, 1 = ψ).
    pub family: usize,
    /// The mode, counted from 1.
    pub mode: usize,
    /// The order of the x-derivative.
    pub deriv: u8,
}

impl Factor {
    /// The `deriv`-th derivative of shape `mode` of `family` (a `const fn`, so generated
    /// tables are constants).
    pub const fn new(family: usize, mode: usize, deriv: u8) -> Self {
        Self {
            family,
            mode,
            deriv,
        }
    }
}

/// One entry of a modal-integral table: `∫ x^x_power Π factors dx` over the bounds
/// `intervals[interval]` given to [`modal_table`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModalEntry<'a> {
    /// The shape factors of the integrand.
    pub factors: &'a [Factor],
    /// The power of x.
    pub x_power: u32,
    /// Which of the table's intervals the integral is over.
    pub interval: usize,
}

impl<'a> ModalEntry<'a> {
    /// An entry (a `const fn`, so generated tables are constants).
    pub const fn new(factors: &'a [Factor], x_power: u32, interval: usize) -> Self {
        Self {
            factors,
            x_power,
            interval,
        }
    }
}

/// Why a quadrature could not be carried out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuadratureError {
    /// A factor names a mode the basis does not have.
    #[error("mode {mode} is out of range: the basis has modes 1..={available}")]
    ModeOutOfRange {
        /// The mode asked for.
        mode: usize,
        /// How many modes the basis has.
        available: usize,
    },
    /// A factor names a family the basis does not have.
    #[error("family {family} is out of range: the basis has families 0..{available}")]
    FamilyOutOfRange {
        /// The family asked for.
        family: usize,
        /// How many families the basis has.
        available: usize,
    },
    /// An integration bound is NaN or infinite.
    #[error("the integration bounds must be finite (got a = {a}, b = {b})")]
    NonFiniteBound {
        /// Lower bound.
        a: f64,
        /// Upper bound.
        b: f64,
    },
    /// The integral came out NaN or infinite (a shape evaluated outside its interval, or an
    /// overflow).
    #[error("the integral over [{a}, {b}] is not finite ({value})")]
    NonFiniteResult {
        /// Lower bound.
        a: f64,
        /// Upper bound.
        b: f64,
        /// The value obtained.
        value: f64,
    },
    /// A rule of order 0 (or too high to compute) was requested.
    #[error("a Gauss–Legendre rule needs an order in 1..={max} (got {order})")]
    InvalidOrder {
        /// The order asked for.
        order: usize,
        /// The largest order supported.
        max: usize,
    },
    /// A composite rule with zero panels was requested.
    #[error("a composite rule needs at least one panel")]
    NoPanels,
    /// A table and its output differ in length.
    #[error("a table of {entries} modal integrals needs as many outputs (got {out})")]
    TableLength {
        /// Entries in the table.
        entries: usize,
        /// Length of the output.
        out: usize,
    },
    /// A table entry names an interval the table does not have.
    #[error("interval {interval} is out of range: the table has intervals 0..{available}")]
    IntervalOutOfRange {
        /// The interval asked for.
        interval: usize,
        /// How many intervals the table has.
        available: usize,
    },
}

/// Largest order [`GaussLegendre::new`] accepts: Newton on the Legendre recurrence is accurate
/// far beyond this, but nothing in flexdyn needs more.
pub const MAX_ORDER: usize = 1024;

/// Orders up to this are cached by [`GaussLegendre::cached`].
pub const MAX_CACHED_ORDER: usize = 64;

/// An n-point Gauss–Legendre rule on `[−1, 1]`: exact for polynomials of degree `2n − 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct GaussLegendre {
    nodes: Vec<f64>,
    weights: Vec<f64>,
}

/// `(P_n(x), P_n′(x))` by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    if n == 0 {
        return (1.0, 0.0);
    }
    let nf = n as f64;
    let dp = nf * (x * p1 - p0) / (x * x - 1.0);
    (p1, dp)
}

impl GaussLegendre {
    /// Computes the `order`-point rule: nodes by Newton's method from Tricomi's initial
    /// guesses, weights `2/((1 − x²)P_n′(x)²)`.
    pub fn new(order: usize) -> Result<Self, QuadratureError> {
        if order == 0 || order > MAX_ORDER {
            return Err(QuadratureError::InvalidOrder {
                order,
                max: MAX_ORDER,
            });
        }
        let n = order;
        let mut nodes = vec![0.0; n];
        let mut weights = vec![0.0; n];
        let nf = n as f64;
        for i in 0..n.div_ceil(2) {
            // i-th largest root.
            let theta = std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5);
            let mut x = theta.cos();
            for _ in 0..100 {
                let (p, dp) = legendre(n, x);
                let dx = p / dp;
                x -= dx;
                if dx.abs() <= 1e-15 {
                    break;
                }
            }
            // One more step at the converged point for the derivative used in the weight.
            let (_, dp) = legendre(n, x);
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            nodes[i] = -x;
            nodes[n - 1 - i] = x;
            weights[i] = w;
            weights[n - 1 - i] = w;
        }
        if n % 2 == 1 {
            nodes[n / 2] = 0.0;
        }
        Ok(Self { nodes, weights })
    }

    /// The rule of `order` (clamped to `1..=MAX_CACHED_ORDER`), computed once per process.
    pub fn cached(order: usize) -> &'static GaussLegendre {
        static CACHE: [OnceLock<GaussLegendre>; MAX_CACHED_ORDER + 1] =
            [const { OnceLock::new() }; MAX_CACHED_ORDER + 1];
        let order = order.clamp(1, MAX_CACHED_ORDER);
        CACHE[order].get_or_init(|| match GaussLegendre::new(order) {
            Ok(rule) => rule,
            // Unreachable: 1 ≤ order ≤ MAX_CACHED_ORDER < MAX_ORDER. A one-point rule keeps
            // this total without a panic.
            Err(_) => GaussLegendre {
                nodes: vec![0.0],
                weights: vec![2.0],
            },
        })
    }

    /// The number of points.
    pub fn order(&self) -> usize {
        self.nodes.len()
    }

    /// The nodes on `[−1, 1]`, increasing.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// The weights, matching [`GaussLegendre::nodes`]; they sum to 2.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `∫_a^b f` by this rule on one panel.
    pub fn integrate<F: FnMut(f64) -> f64>(&self, mut f: F, a: f64, b: f64) -> f64 {
        let half = 0.5 * (b - a);
        let mid = 0.5 * (a + b);
        let mut sum = 0.0;
        for (x, w) in self.nodes.iter().zip(&self.weights) {
            sum += w * f(mid + half * x);
        }
        sum * half
    }

    /// `∫_a^b f` by this rule on `panels` equal panels (one panel if `panels` is 0).
    pub fn integrate_composite<F: FnMut(f64) -> f64>(
        &self,
        mut f: F,
        a: f64,
        b: f64,
        panels: usize,
    ) -> f64 {
        let panels = panels.max(1);
        let h = (b - a) / panels as f64;
        let mut sum = 0.0;
        for k in 0..panels {
            let lo = a + k as f64 * h;
            let hi = if k + 1 == panels { b } else { lo + h };
            sum += self.integrate(&mut f, lo, hi);
        }
        sum
    }
}

/// `∫_a^b f` by the composite `order`-point rule on `panels` panels, validating the arguments.
pub fn composite<F: FnMut(f64) -> f64>(
    f: F,
    a: f64,
    b: f64,
    order: usize,
    panels: usize,
) -> Result<f64, QuadratureError> {
    if !(a.is_finite() && b.is_finite()) {
        return Err(QuadratureError::NonFiniteBound { a, b });
    }
    if panels == 0 {
        return Err(QuadratureError::NoPanels);
    }
    let value = if (1..=MAX_CACHED_ORDER).contains(&order) {
        GaussLegendre::cached(order).integrate_composite(f, a, b, panels)
    } else {
        GaussLegendre::new(order)?.integrate_composite(f, a, b, panels)
    };
    finite(value, a, b)
}

fn finite(value: f64, a: f64, b: f64) -> Result<f64, QuadratureError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(QuadratureError::NonFiniteResult { a, b, value })
    }
}

/// Points per panel of [`modal_integral`].
pub const MODAL_ORDER: usize = 20;

/// Largest phase of the integrand (radians) that one panel of [`modal_integral`] carries.
pub const MODAL_PHASE_PER_PANEL: f64 = 8.0;

/// Panels [`modal_integral`] uses for `factors`: the product's phase over the interval is
/// bounded by `π·Σ(mode + 1)` (mode `j` of a clamped–clamped beam has wave number below
/// `(j + 1)π/L`, also for the Timoshenko second spectrum, and its boundary layers decay at a
/// rate below that too), and each panel carries at most [`MODAL_PHASE_PER_PANEL`] of it, which
/// the 20-point rule integrates to about 1e-15 relative.
pub fn modal_panels(factors: &[Factor]) -> usize {
    let phase: f64 = factors
        .iter()
        .map(|f| std::f64::consts::PI * (f.mode as f64 + 1.0))
        .sum();
    ((phase / MODAL_PHASE_PER_PANEL).ceil() as usize).max(1)
}

/// ∫_a^b x^x_power Π factors dx, by composite Gauss–Legendre sized to the highest mode.
///
/// The rule has [`MODAL_ORDER`] points (plus `x_power/2`, so the monomial is integrated
/// exactly) on each of [`modal_panels`] equal panels. With no factors, it integrates `x^x_power`.
pub fn modal_integral<S: ModeShapes + ?Sized>(
    shapes: &S,
    factors: &[Factor],
    x_power: u32,
    a: f64,
    b: f64,
) -> Result<f64, QuadratureError> {
    if !(a.is_finite() && b.is_finite()) {
        return Err(QuadratureError::NonFiniteBound { a, b });
    }
    check_factors(shapes, factors)?;
    let order = MODAL_ORDER + (x_power as usize).div_ceil(2);
    let rule = GaussLegendre::cached(order);
    let power = i32::try_from(x_power).unwrap_or(i32::MAX);
    let value = rule.integrate_composite(
        |x| {
            let mut v = x.powi(power);
            for f in factors {
                v *= shapes.shape(f.family, f.mode, f.deriv, x);
            }
            v
        },
        a,
        b,
        modal_panels(factors),
    );
    finite(value, a, b)
}

/// Checks that every factor names a family and a mode that `shapes` has.
fn check_factors<S: ModeShapes + ?Sized>(
    shapes: &S,
    factors: &[Factor],
) -> Result<(), QuadratureError> {
    let (modes, families) = (shapes.modes(), shapes.families());
    for f in factors {
        if f.family >= families {
            return Err(QuadratureError::FamilyOutOfRange {
                family: f.family,
                available: families,
            });
        }
        if f.mode == 0 || f.mode > modes {
            return Err(QuadratureError::ModeOutOfRange {
                mode: f.mode,
                available: modes,
            });
        }
    }
    Ok(())
}

/// A whole table of modal integrals at once: `out[k]` becomes
/// `∫ x^p Π factors dx` of `entries[k]` over `intervals[entries[k].interval]`.
///
/// Per interval, one composite rule serves every entry on it: [`MODAL_ORDER`] points (plus
/// half the largest power of x) on the largest [`modal_panels`] count among them, so each
/// entry gets at least the rule [`modal_integral`] would give it. Each distinct shape is
/// evaluated once per node and the products are formed there: O(shapes · nodes) shape
/// evaluations for the table instead of O(entries · factors · nodes). The results agree with
/// [`modal_integral`] to rounding (relative to `∫|integrand|`; the unit tests check it).
pub fn modal_table<S: ModeShapes + ?Sized>(
    shapes: &S,
    entries: &[ModalEntry<'_>],
    intervals: &[(f64, f64)],
    out: &mut [f64],
) -> Result<(), QuadratureError> {
    if out.len() != entries.len() {
        return Err(QuadratureError::TableLength {
            entries: entries.len(),
            out: out.len(),
        });
    }
    for e in entries {
        if e.interval >= intervals.len() {
            return Err(QuadratureError::IntervalOutOfRange {
                interval: e.interval,
                available: intervals.len(),
            });
        }
        check_factors(shapes, e.factors)?;
    }
    out.fill(0.0);
    // The entries of each interval, so that every interval costs only its own entries.
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); intervals.len()];
    for (k, e) in entries.iter().enumerate() {
        members[e.interval].push(k);
    }
    // Scratch, reused across intervals: the distinct shapes of an interval, each member's
    // factors as indices into them, the shape values at a node, per-panel sums.
    let mut distinct: Vec<Factor> = Vec::new();
    let mut slots: Vec<usize> = Vec::new();
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    let mut powers: Vec<i32> = Vec::new();
    let mut values: Vec<f64> = Vec::new();
    let mut panel_sum: Vec<f64> = Vec::new();
    for (&(a, b), on) in intervals.iter().zip(&members) {
        if on.is_empty() {
            continue;
        }
        if !(a.is_finite() && b.is_finite()) {
            return Err(QuadratureError::NonFiniteBound { a, b });
        }
        let panels = on.iter().map(|&k| modal_panels(entries[k].factors)).max();
        let panels = panels.unwrap_or(1);
        let max_power = on.iter().map(|&k| entries[k].x_power).max().unwrap_or(0);
        let rule = GaussLegendre::cached(MODAL_ORDER + (max_power as usize).div_ceil(2));
        distinct.clear();
        distinct.extend(on.iter().flat_map(|&k| entries[k].factors.iter()));
        distinct.sort_unstable();
        distinct.dedup();
        // `slots[ranges[m].0..ranges[m].1]` are member m's factors.
        slots.clear();
        ranges.clear();
        powers.clear();
        for &k in on {
            let from = slots.len();
            let index = |f: &Factor| distinct.binary_search(f).unwrap_or(0);
            slots.extend(entries[k].factors.iter().map(index));
            ranges.push((from, slots.len()));
            powers.push(i32::try_from(entries[k].x_power).unwrap_or(i32::MAX));
        }
        values.clear();
        values.resize(distinct.len(), 0.0);
        panel_sum.clear();
        panel_sum.resize(on.len(), 0.0);
        let h = (b - a) / panels as f64;
        for p in 0..panels {
            let lo = a + p as f64 * h;
            let hi = if p + 1 == panels { b } else { lo + h };
            let (half, mid) = (0.5 * (hi - lo), 0.5 * (lo + hi));
            panel_sum.fill(0.0);
            for (t, w) in rule.nodes().iter().zip(rule.weights()) {
                let x = mid + half * t;
                for (v, f) in values.iter_mut().zip(&distinct) {
                    *v = shapes.shape(f.family, f.mode, f.deriv, x);
                }
                for ((sum, &(from, to)), &power) in panel_sum.iter_mut().zip(&ranges).zip(&powers) {
                    let mut v = x.powi(power);
                    for &s in &slots[from..to] {
                        v *= values[s];
                    }
                    *sum += w * v;
                }
            }
            for (&k, sum) in on.iter().zip(&panel_sum) {
                out[k] += sum * half;
            }
        }
        for &k in on {
            out[k] = finite(out[k], a, b)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_two_and_nodes_are_symmetric() {
        for n in [1, 2, 5, 20, 64, 200] {
            let r = GaussLegendre::new(n).unwrap();
            let s: f64 = r.weights().iter().sum();
            assert!((s - 2.0).abs() < 1e-13, "order {n}: sum {s}");
            for i in 0..n {
                assert_eq!(r.nodes()[i], -r.nodes()[n - 1 - i]);
            }
            assert!(r.nodes().windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn known_two_point_rule() {
        let r = GaussLegendre::new(2).unwrap();
        let x = 1.0 / 3f64.sqrt();
        assert!((r.nodes()[1] - x).abs() < 2e-16);
        assert!((r.weights()[0] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn order_zero_is_an_error() {
        assert!(matches!(
            GaussLegendre::new(0),
            Err(QuadratureError::InvalidOrder { order: 0, .. })
        ));
        assert!(matches!(
            composite(|x| x, 0.0, 1.0, 0, 1),
            Err(QuadratureError::InvalidOrder { .. })
        ));
        assert_eq!(
            composite(|x| x, 0.0, 1.0, 3, 0),
            Err(QuadratureError::NoPanels)
        );
        assert!(matches!(
            composite(|x| x, 0.0, f64::NAN, 3, 1),
            Err(QuadratureError::NonFiniteBound { .. })
        ));
    }

    /// Every integral of a 3-RPR-like table at r modes, on a real Timoshenko basis, by
    /// [`modal_table`] against one [`modal_integral`] each, relative to `∫|integrand|`.
    #[test]
    fn table_agrees_with_one_integral_at_a_time() {
        use crate::basis::{FrequencyEquation, LinkProperties, Normalisation, TimoshenkoBasis};
        let link = LinkProperties::table1();
        let len = link.length;
        for r in [3usize, 12] {
            let b = TimoshenkoBasis::new(&link, r, FrequencyEquation::Full, Normalisation::MaxPhi)
                .unwrap();
            let mut factors: Vec<Vec<Factor>> = Vec::new();
            let mut powers = Vec::new();
            for j in 1..=r {
                factors.push(vec![Factor::new(0, j, 0)]);
                powers.push(1);
                for k in j..=r {
                    for (fj, fk) in [((0, 0), (0, 0)), ((0, 1), (1, 0)), ((1, 1), (1, 1))] {
                        factors.push(vec![Factor::new(fj.0, j, fj.1), Factor::new(fk.0, k, fk.1)]);
                        powers.push(0);
                    }
                }
            }
            factors.push(vec![]);
            powers.push(2);
            // The same table twice, the second copy over a shorter interval.
            let n = factors.len();
            let entries: Vec<ModalEntry<'_>> = (0..2 * n)
                .map(|k| ModalEntry::new(&factors[k % n], powers[k % n], k / n))
                .collect();
            let intervals = [(0.0, len), (0.1 * len, 0.7 * len)];
            let check = |got: &[f64]| {
                for (e, &g) in entries.iter().zip(got) {
                    let (a, b_) = intervals[e.interval];
                    let one = modal_integral(&b, e.factors, e.x_power, a, b_).unwrap();
                    let abs = composite(
                        |x| {
                            let v: f64 = e
                                .factors
                                .iter()
                                .map(|f| b.shape(f.family, f.mode, f.deriv, x))
                                .product();
                            (v * x.powi(e.x_power as i32)).abs()
                        },
                        a,
                        b_,
                        MODAL_ORDER,
                        4 * modal_panels(e.factors),
                    )
                    .unwrap();
                    assert!((g - one).abs() <= 1e-13 * abs, "{e:?}: {g} vs {one}");
                }
            };
            let mut got = vec![0.0; entries.len()];
            modal_table(&b, &entries, &intervals, &mut got).unwrap();
            check(&got);
        }
    }

    #[test]
    fn bad_tables_are_typed_errors() {
        use crate::basis::{FrequencyEquation, LinkProperties, Normalisation, TimoshenkoBasis};
        let link = LinkProperties::table1();
        let b =
            TimoshenkoBasis::new(&link, 2, FrequencyEquation::Full, Normalisation::MaxPhi).unwrap();
        let ok = [Factor::new(0, 1, 0)];
        let mut one = [0.0];
        assert_eq!(
            modal_table(&b, &[ModalEntry::new(&ok, 0, 0)], &[(0.0, 1.0)], &mut []),
            Err(QuadratureError::TableLength { entries: 1, out: 0 })
        );
        assert_eq!(
            modal_table(&b, &[ModalEntry::new(&ok, 0, 1)], &[(0.0, 1.0)], &mut one),
            Err(QuadratureError::IntervalOutOfRange {
                interval: 1,
                available: 1
            })
        );
        assert_eq!(
            modal_table(
                &b,
                &[ModalEntry::new(&[Factor::new(0, 3, 0)], 0, 0)],
                &[(0.0, 1.0)],
                &mut one
            ),
            Err(QuadratureError::ModeOutOfRange {
                mode: 3,
                available: 2
            })
        );
        assert_eq!(
            modal_table(
                &b,
                &[ModalEntry::new(&[Factor::new(2, 1, 0)], 0, 0)],
                &[(0.0, 1.0)],
                &mut one
            ),
            Err(QuadratureError::FamilyOutOfRange {
                family: 2,
                available: 2
            })
        );
        assert!(matches!(
            modal_table(
                &b,
                &[ModalEntry::new(&ok, 0, 0)],
                &[(0.0, f64::INFINITY)],
                &mut one
            ),
            Err(QuadratureError::NonFiniteBound { .. })
        ));
        // An interval no entry uses is not evaluated (its bounds do not matter).
        assert!(
            modal_table(
                &b,
                &[ModalEntry::new(&ok, 0, 0)],
                &[(0.0, 1.0), (f64::NAN, 0.0)],
                &mut one
            )
            .is_ok()
        );
    }
}
