//! Bracketed root finding: Brent's method, and a phase-controlled scan that finds the first
//! `n` roots of an oscillating function without gaps.

/// Brent's method on `[a, b]` where `fa = f(a)` and `fb = f(b)` have opposite signs (or one is
/// zero). Converges to full double precision; returns the root.
pub(crate) fn brent<F: Fn(f64) -> f64>(f: &F, a: f64, b: f64, fa: f64, fb: f64) -> f64 {
    let (mut a, mut b, mut fa, mut fb) = (a, b, fa, fb);
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let mut c = a;
    let mut fc = fa;
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 1e-300;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b);
    }
    b
}

/// Minimises `g` on `[a, b]` by golden-section search; returns `(x, g(x))`.
fn golden_min<G: Fn(f64) -> f64>(g: &G, a: f64, b: f64) -> (f64, f64) {
    let inv_phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (a, b);
    let mut x1 = b - inv_phi * (b - a);
    let mut x2 = a + inv_phi * (b - a);
    let mut g1 = g(x1);
    let mut g2 = g(x2);
    for _ in 0..80 {
        if g1 < 0.0 || g2 < 0.0 {
            break;
        }
        if (b - a).abs() <= 4.0 * f64::EPSILON * b.abs() {
            break;
        }
        if g1 < g2 {
            b = x2;
            x2 = x1;
            g2 = g1;
            x1 = b - inv_phi * (b - a);
            g1 = g(x1);
        } else {
            a = x1;
            x1 = x2;
            g1 = g2;
            x2 = a + inv_phi * (b - a);
            g2 = g(x2);
        }
    }
    if g1 < g2 { (x1, g1) } else { (x2, g2) }
}

/// Outcome of a scan: the roots found, in increasing order, and where the scan stopped.
pub(crate) struct Scan {
    pub roots: Vec<f64>,
    pub stopped_at: f64,
}

/// Largest change of any oscillation phase allowed between two scan samples, in radians.
/// Two simple roots closer than this (in phase) show no sign change; they are caught by the
/// close-pair check below.
const MAX_PHASE_STEP: f64 = std::f64::consts::PI / 24.0;

/// Finds the first `count` roots of `f` above `start`.
///
/// `phases(p)` returns the oscillation phases of `f` at `p` (for a beam, the wave numbers times
/// the length); the step is chosen so that no phase advances by more than
/// [`MAX_PHASE_STEP`]. Each sign change is refined by Brent's method and accepted only if
/// `|f|` at the root is below `|f|` at both bracket ends (a sign change through a pole or a
/// jump would fail this). A local minimum of `|f|` without a sign change is searched for a
/// close pair of roots. `max_steps` bounds the work.
pub(crate) fn scan<F, P>(f: &F, phases: &P, count: usize, start: f64, max_steps: usize) -> Scan
where
    F: Fn(f64) -> f64,
    P: Fn(f64) -> [f64; 2],
{
    let mut roots = Vec::with_capacity(count);
    let mut p0 = start;
    let mut f0 = f(p0);
    let mut ph0 = phases(p0);
    let mut h = 0.1 * start;
    let mut before: Option<(f64, f64)> = None;
    let mut steps = 0;
    while roots.len() < count && steps < max_steps {
        steps += 1;
        let (p1, ph1) = loop {
            let p1 = p0 + h;
            let ph1 = phases(p1);
            let dphi = (ph1[0] - ph0[0]).abs().max((ph1[1] - ph0[1]).abs());
            if dphi <= MAX_PHASE_STEP || h <= 1e-12 * p0 {
                break (p1, ph1);
            }
            h *= 0.5;
        };
        let f1 = f(p1);
        if !f1.is_finite() {
            break;
        }
        if f0 == 0.0 {
            roots.push(p0);
        } else if f1 != 0.0 && (f0 > 0.0) != (f1 > 0.0) {
            let r = brent(f, p0, p1, f0, f1);
            if f(r).abs() <= f0.abs().max(f1.abs()) {
                roots.push(r);
            }
        } else if let Some((pm, fm)) = before
            && (fm > 0.0) == (f0 > 0.0)
            && f0.abs() < fm.abs()
            && f0.abs() < f1.abs()
        {
            // |f| dips without a sign change: look for a close pair of roots in [pm, p1].
            let s = f0.signum();
            let g = |x: f64| s * f(x);
            let (xm, gm) = golden_min(&g, pm, p1);
            if gm < 0.0 {
                let fxm = f(xm);
                roots.push(brent(f, pm, xm, fm, fxm));
                roots.push(brent(f, xm, p1, fxm, f1));
            }
        }
        before = Some((p0, f0));
        p0 = p1;
        f0 = f1;
        ph0 = ph1;
        h *= 1.25;
    }
    roots.truncate(count);
    Scan {
        roots,
        stopped_at: p0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_sqrt2_to_full_precision() {
        let f = |x: f64| x * x - 2.0;
        let r = brent(&f, 0.0, 2.0, f(0.0), f(2.0));
        assert!((r - 2f64.sqrt()).abs() <= 2.0 * f64::EPSILON * 2f64.sqrt());
    }

    #[test]
    fn scan_finds_sine_zeros_without_gaps() {
        // sin has zeros at kπ; phase = x.
        let f = |x: f64| x.sin();
        let ph = |x: f64| [x, 0.0];
        let s = scan(&f, &ph, 40, 0.5, 100_000);
        assert_eq!(s.roots.len(), 40);
        for (k, r) in s.roots.iter().enumerate() {
            let exact = (k + 1) as f64 * std::f64::consts::PI;
            assert!(
                (r - exact).abs() < 1e-13 * exact,
                "root {k}: {r} vs {exact}"
            );
        }
    }

    #[test]
    fn scan_finds_a_close_pair_without_sign_change_between_samples() {
        // (x − 5)² − 1e-6 has roots 5 ± 1e-3: far closer than one scan step.
        let f = |x: f64| (x - 5.0).powi(2) - 1e-6;
        let ph = |x: f64| [x, 0.0];
        let s = scan(&f, &ph, 2, 1.0, 10_000);
        assert_eq!(s.roots.len(), 2);
        assert!((s.roots[0] - 4.999).abs() < 1e-12);
        assert!((s.roots[1] - 5.001).abs() < 1e-12);
    }

    #[test]
    fn scan_rejects_a_pole() {
        // tan-like: 1/(x − 2) changes sign at the pole x = 2 but has no root; x − 3 has one at 3.
        let f = |x: f64| (x - 3.0) / (x - 2.0);
        let ph = |x: f64| [x, 0.0];
        let s = scan(&f, &ph, 1, 1.0, 10_000);
        assert_eq!(s.roots.len(), 1);
        assert!((s.roots[0] - 3.0).abs() < 1e-14);
    }
}
