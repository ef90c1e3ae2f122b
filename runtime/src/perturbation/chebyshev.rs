//! The Chebyshev scheme: every order as polynomial amplitudes times `exp(iω_j t)` on panels
//! that resolve the forcing, each oscillator solved in closed form.
//!
//! **Panels.** The span is cut into `P` equal panels (`P = 1, 2, 4, …`); on each, with local
//! time `τ ∈ [−1, 1]` (`t = c + hτ`), `f(t)` and `K(t)` are sampled at the `D + 1`
//! Chebyshev–Lobatto points and interpolated by polynomials of degree `D`. Nothing here
//! depends on the modal frequencies, so the number of panels is set by how fast the forcing
//! varies.
//!
//! **Representation.** Per independent block of `(M, K0, K(t))` (found from the exact zeros),
//! in the block's modal coordinates, every order of mode `l` on a panel is
//!
//! ```text
//! η_l(τ) = Re Σ_s A_{l,s}(τ) exp(iμ_s τ),   μ_0 = 0,   μ_s = ω_s h for the "fast" modes s
//! ```
//!
//! with `A_{l,s}` complex polynomials of degree `D` (Chebyshev coefficients). A mode is fast
//! on a panel when `ω h ≥ Θ = 1`; slower modes are polynomials themselves (slot 0). The
//! forcing of order `k`, `−Φᵀ K(t) Φ η_{k−1}`, is then again such a sum (products of
//! polynomials taken at the nodes), and its frequencies stay in the same set.
//!
//! **Each oscillator in closed form.** `η'' + w² η = P(τ) e^{iμτ}` (`w = ωh`) has, with
//! `ν₁ = μ − w`, `ν₂ = μ + w`, the polynomial particular solution `Q e^{iμτ}`,
//! `(d/dτ + iν₁)(d/dτ + iν₂) Q = P`, found by two first-order back-substitutions on the
//! Chebyshev coefficients when `|ν₁|, |ν₂| ≥ Θ`. Near resonance (`|ν₁| < Θ`, including
//! `μ = w`, the secular case) the part `e^{iwτ} ∫ e^{iν₁σ} P dσ / 2iw` is kept at the mode's
//! own frequency with the slow factor `e^{iν₁σ}` folded into the polynomial. A slow mode's
//! response to slow forcing is the exact series `Σ (−w²)ᵏ I^{2k+2} G` of repeated Chebyshev
//! integrals. The homogeneous part (`A cos wτ + B sin wτ`, or its polynomial for a slow mode)
//! matches the value and rate at the panel's start. Polynomial forcing is therefore
//! integrated exactly, to every order, and the cost per panel is independent of `ω_max`.
//!
//! **Cost.** Per block, the samples of `K(t)` are written as `Σ_a c_a(t) K_a` with as few
//! constant matrices `K_a` as they need (Gram–Schmidt on the node matrices; the 3-RPR chains'
//! `K(t) = −β̇ᵢ² ρ₁ Q¹` needs one, a general `K(t)` at most one per node), so `Φᵀ K_a Φ` and
//! ε are computed once per matrix, not per node. All amplitudes of a block and order are
//! transformed between node values and coefficients by one matrix product, the forcing
//! products are one product per node (or, while few amplitudes are non-zero, as for order 1,
//! only those), and the output is two products per panel and block. What Gram–Schmidt drops
//! (at most `RANK_TOL` of a node's `K`) is added to the interpolation bound.
//!
//! **Error estimates.** Per order, the interpolation error is bounded from the last two
//! Chebyshev coefficients of every interpolated forcing (`|δη| ≤ T max|δg| / ω`, or
//! `T² max|δg| / 2`, the Duhamel bound) plus what truncating an amplitude to degree `D`
//! dropped; the panels are doubled until the sum over the orders is below `tol` times the
//! solution. The size of each order is its max norm over the Chebyshev nodes of all panels.
//! (A bound by the sums of the amplitudes' coefficients would be rigorous but useless: near
//! the slow-mode limit the slots' particular and homogeneous parts cancel by orders of
//! magnitude.)

use nalgebra::{Complex, DMatrix, DMatrixView, DMatrixViewMut, DVector};

use super::{
    PerturbationError, PerturbationOptions, PerturbationSolution, check_dim, eval_parametric,
    validate_problem,
};

type C = Complex<f64>;

/// Frequencies (in radians per panel half-width) below which an exponential is treated as
/// slow, i.e. folded into a polynomial: the back-substitution of `U' + iνU = P` amplifies
/// rounding in the top coefficients by about `2^D D!/ν^D`, harmless for `ν ≥ 1` at `D ≤ 24`.
const THETA: f64 = 1.0;

/// Chebyshev–Lobatto points and the transforms between values and coefficients.
struct Cheb {
    d: usize,
    /// `x_j = cos(π j / d)`, from 1 down to −1.
    x: Vec<f64>,
    /// coefficients = `v2c` · values.
    v2c: DMatrix<f64>,
    /// `v2cᵀ`: many rows of values at once are transformed by one product, `rows · v2cᵀ`.
    v2c_t: DMatrix<f64>,
    /// `c2vᵀ`, likewise for coefficients to values.
    c2v_t: DMatrix<f64>,
}

impl Cheb {
    fn new(d: usize) -> Self {
        let pi = std::f64::consts::PI;
        let x: Vec<f64> = (0..=d).map(|j| (pi * j as f64 / d as f64).cos()).collect();
        let c2v = DMatrix::from_fn(d + 1, d + 1, |j, k| (pi * (j * k) as f64 / d as f64).cos());
        let v2c = DMatrix::from_fn(d + 1, d + 1, |k, j| {
            let wj = if j == 0 || j == d { 0.5 } else { 1.0 };
            let wk = if k == 0 || k == d { 0.5 } else { 1.0 };
            2.0 / d as f64 * wj * wk * (pi * (j * k) as f64 / d as f64).cos()
        });
        Cheb {
            d,
            x,
            v2c_t: v2c.transpose(),
            c2v_t: c2v.transpose(),
            v2c,
        }
    }

    /// Complex coefficients from complex values (two real transforms).
    fn coeffs(&self, values: &[C]) -> Vec<C> {
        let n = self.d + 1;
        (0..n)
            .map(|k| {
                let mut acc = C::new(0.0, 0.0);
                for (j, v) in values.iter().enumerate() {
                    acc += v * self.v2c[(k, j)];
                }
                acc
            })
            .collect()
    }
}

/// `|c_{D−1}| + |c_D|`: the usual estimate of a Chebyshev interpolant's error.
fn tail(c: &[C]) -> f64 {
    let n = c.len();
    c[n - 1].norm() + c[n - 2].norm()
}

/// Coefficients of `∫_{−1}^τ f` (one longer).
fn integ(c: &[C]) -> Vec<C> {
    let n = c.len();
    let at = |k: usize| if k < n { c[k] } else { C::new(0.0, 0.0) };
    let mut f = vec![C::new(0.0, 0.0); n + 1];
    f[1] = at(0) - at(2) * 0.5;
    for (k, fk) in f.iter_mut().enumerate().skip(2) {
        *fk = (at(k - 1) - at(k + 1)) / (2.0 * k as f64);
    }
    let mut s = C::new(0.0, 0.0);
    for (k, fk) in f.iter().enumerate().skip(1) {
        s += if k % 2 == 0 { *fk } else { -*fk };
    }
    f[0] = -s;
    f
}

/// The polynomial `U` with `U' + iνU = p` (`ν ≠ 0`), by back-substitution from the top.
fn solve1(p: &[C], nu: f64) -> Vec<C> {
    let n = p.len();
    let inv = C::new(0.0, -1.0 / nu); // 1/(iν)
    let mut u = vec![C::new(0.0, 0.0); n];
    // d[k]: coefficient k of U' (before halving d[0]); d[k] = d[k+2] + 2(k+1) u[k+1].
    let (mut d1, mut d2) = (C::new(0.0, 0.0), C::new(0.0, 0.0)); // d[k+1], d[k+2]
    for k in (0..n).rev() {
        let dk = if k + 1 < n {
            d2 + u[k + 1] * (2.0 * (k + 1) as f64)
        } else {
            C::new(0.0, 0.0)
        };
        let dk_used = if k == 0 { dk * 0.5 } else { dk };
        u[k] = (p[k] - dk_used) * inv;
        d2 = d1;
        d1 = dk;
    }
    u
}

/// Value and τ-derivative at `τ = −1` (`end = false`) or `τ = 1`.
fn ends(c: &[C], end: bool) -> (C, C) {
    let (mut v, mut dv) = (C::new(0.0, 0.0), C::new(0.0, 0.0));
    for (k, ck) in c.iter().enumerate() {
        let k2 = (k * k) as f64;
        if end || k % 2 == 0 {
            v += ck;
        } else {
            v -= ck;
        }
        if end || k % 2 == 1 {
            dv += ck * k2;
        } else {
            dv -= ck * k2;
        }
    }
    (v, dv)
}

/// One independent block of coordinates and its modes.
struct Block {
    /// The global coordinates of the block.
    idx: Vec<usize>,
    /// Mass-normalised modes, columns (`q_block = Φ η`).
    phi: DMatrix<f64>,
    omega: Vec<f64>,
    /// The eigenvalues `ω²` as computed (negative or NaN ones are refused after all blocks).
    lambda: Vec<f64>,
    /// Modal initial values and rates.
    eta0: Vec<f64>,
    etad0: Vec<f64>,
}

/// Connected components of the coupling pattern, each sorted, in order of first coordinate.
fn components(n: usize, coupled: &dyn Fn(usize, usize) -> bool) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for i in 0..n {
        for j in 0..i {
            if coupled(i, j) {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut root_of: Vec<Option<usize>> = vec![None; n];
    for i in 0..n {
        let r = find(&mut parent, i);
        match root_of[r] {
            Some(g) => out[g].push(i),
            None => {
                root_of[r] = Some(out.len());
                out.push(vec![i]);
            }
        }
    }
    out
}

/// Modes of every block; the frequency check counts modes over all blocks, ascending.
fn blocks(
    m: &DMatrix<f64>,
    k0: &DMatrix<f64>,
    groups: &[Vec<usize>],
    q0: &DVector<f64>,
    qd0: &DVector<f64>,
) -> Result<Vec<Block>, PerturbationError> {
    let mut out: Vec<Block> = Vec::new();
    let mut all: Vec<f64> = Vec::new();
    // The blocks' (M, K0) and modes so far: identical chains (the 3-RPR stage's three) share
    // their modes instead of solving the same eigenproblem again.
    let mut seen: Vec<(DMatrix<f64>, DMatrix<f64>, usize)> = Vec::new();
    for idx in groups {
        let nb = idx.len();
        let mb = DMatrix::from_fn(nb, nb, |r, c| m[(idx[r], idx[c])]);
        let kb = DMatrix::from_fn(nb, nb, |r, c| k0[(idx[r], idx[c])]);
        let qb = DVector::from_fn(nb, |r, _| q0[idx[r]]);
        let vb = DVector::from_fn(nb, |r, _| qd0[idx[r]]);
        let twin = seen
            .iter()
            .find(|(ms, ks, _)| *ms == mb && *ks == kb)
            .map(|&(_, _, b)| b);
        let (phi, lambda) = match twin {
            Some(b) => (out[b].phi.clone(), out[b].lambda.clone()),
            None => {
                let chol = mb
                    .clone()
                    .cholesky()
                    .ok_or(PerturbationError::MassNotPositiveDefinite)?;
                let l = chol.l();
                let linv_k = l
                    .solve_lower_triangular(&kb)
                    .ok_or(PerturbationError::MassNotPositiveDefinite)?;
                let a = l
                    .solve_lower_triangular(&linv_k.transpose())
                    .ok_or(PerturbationError::MassNotPositiveDefinite)?;
                let a = (&a + a.transpose()) * 0.5;
                let eig = a.symmetric_eigen();
                let mut order: Vec<usize> = (0..nb).collect();
                order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
                let lambda: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
                let v = DMatrix::from_fn(nb, nb, |r, c| eig.eigenvectors[(r, order[c])]);
                let phi = l
                    .transpose()
                    .solve_upper_triangular(&v)
                    .ok_or(PerturbationError::MassNotPositiveDefinite)?;
                (phi, lambda)
            }
        };
        all.extend_from_slice(&lambda);
        let pm = phi.transpose() * &mb;
        if twin.is_none() {
            seen.push((mb, kb, out.len()));
        }
        out.push(Block {
            idx: idx.clone(),
            eta0: (&pm * qb).iter().copied().collect(),
            etad0: (&pm * vb).iter().copied().collect(),
            phi,
            omega: lambda.iter().map(|l| l.max(0.0).sqrt()).collect(),
            lambda,
        });
    }
    all.sort_by(f64::total_cmp);
    let largest = all.last().copied().unwrap_or(0.0);
    for (i, &lam) in all.iter().enumerate() {
        if lam.is_nan() || lam <= 0.0 || lam <= 1e-12 * largest.abs() {
            return Err(PerturbationError::NonPositiveStiffness {
                mode: i + 1,
                eigenvalue: lam,
                largest,
            });
        }
    }
    Ok(out)
}

/// One block's `K(t)` at the nodes as `Σ_a c_a(t) K_a`, with constant matrices `K_a` found
/// from the samples themselves (Gram–Schmidt on the node matrices, Frobenius inner product),
/// so the modal projection `Φᵀ K_a Φ` is made once per matrix instead of once per node. A
/// 3-RPR chain's `K(t) = −β̇ᵢ² ρ₁ Q¹` is one matrix; a general `K(t)` has at most one per node.
struct Parametric {
    /// `Φᵀ K_a Φ`.
    modal: Vec<DMatrix<f64>>,
    /// Their transposes (the dense forcing product multiplies from the right).
    modal_t: Vec<DMatrix<f64>>,
    /// `[panel]` → the factors `c_a` at the nodes, `R × (D + 1)`, nodes in the order of
    /// `Cheb::x`.
    factors: Vec<DMatrix<f64>>,
    /// A bound on `‖Φᵀ δK Φ‖_F` for the part `δK` of a node's matrix left outside the span
    /// (at most `RANK_TOL` of that node's own norm: rounding, for the 3-RPR models).
    dropped: f64,
}

/// `y += a x` for matrices of one shape.
fn add_scaled(y: &mut DMatrix<f64>, a: f64, x: &DMatrix<f64>) {
    for (yi, xi) in y.as_mut_slice().iter_mut().zip(x.as_slice()) {
        *yi += a * xi;
    }
}

/// Duhamel's bound on an undamped oscillator of frequency `w` driven from rest over a span
/// `span` (the same units): `|η| ≤ min(span/w, span²/2) · max|g|`.
fn duhamel(span: f64, w: f64) -> f64 {
    (span / w).min(0.5 * span * span)
}

/// The share of the tolerance (times the solution) that leaving out small forcing pairs may
/// cost, over all orders (see `Run::prune`).
const PRUNE_SHARE: f64 = 0.2;

/// Relative size (Frobenius) below which the part of a node's `K(t)` outside the span of the
/// matrices found so far is dropped; the dropped part enters the interpolation bound.
const RANK_TOL: f64 = 1e-13;

/// The span of a block's node matrices while they are sampled.
#[derive(Default)]
struct Span {
    /// Orthonormal (Frobenius) basis, in the block's coordinates.
    basis: Vec<DMatrix<f64>>,
    /// `[panel][node]` → the coefficients on the basis as it was when the node was added.
    coef: Vec<Vec<Vec<f64>>>,
    /// The largest dropped residual (Frobenius).
    dropped: f64,
}

impl Span {
    /// The coefficients of `kb` on the basis, extended by `kb`'s residual when that is not
    /// negligible (classical Gram–Schmidt, twice, for orthogonality to rounding).
    fn add(&mut self, kb: &DMatrix<f64>) -> Vec<f64> {
        let norm = kb.norm();
        let mut c = vec![0.0; self.basis.len()];
        if norm == 0.0 {
            return c;
        }
        let mut r = kb.clone();
        for _ in 0..2 {
            for (ca, u) in c.iter_mut().zip(&self.basis) {
                let d = u.dot(&r);
                *ca += d;
                add_scaled(&mut r, -d, u);
            }
        }
        let rn = r.norm();
        if rn > RANK_TOL * norm {
            r /= rn;
            self.basis.push(r);
            c.push(rn);
        } else {
            self.dropped = self.dropped.max(rn);
        }
        c
    }

    /// The modal form of the span on `bl`'s modes, and the block's share of ε: the largest
    /// `Σ_a |c_a| ‖Ω⁻¹ Φᵀ K_a Φ Ω⁻¹‖₂` over the nodes (exact when there is one matrix).
    fn modal(self, bl: &Block, nd: usize) -> (Parametric, f64) {
        let nb = bl.idx.len();
        let pt = bl.phi.transpose();
        let modal: Vec<DMatrix<f64>> = self.basis.iter().map(|u| &pt * u * &bl.phi).collect();
        let sigma: Vec<f64> = modal
            .iter()
            .map(|m| {
                let scaled =
                    DMatrix::from_fn(nb, nb, |r, s| m[(r, s)] / (bl.omega[r] * bl.omega[s]));
                let asym = (&scaled - scaled.transpose()).amax();
                if asym <= 1e-12 * scaled.amax() {
                    scaled.symmetric_eigenvalues().amax()
                } else {
                    scaled.singular_values().max()
                }
            })
            .collect();
        let rank = modal.len();
        let factors: Vec<DMatrix<f64>> = self
            .coef
            .iter()
            .map(|nodes| DMatrix::from_fn(rank, nd, |a, j| nodes[j].get(a).copied().unwrap_or(0.0)))
            .collect();
        let mut epsilon: f64 = 0.0;
        for f in &factors {
            for j in 0..nd {
                let e: f64 = (0..rank).map(|a| f[(a, j)].abs() * sigma[a]).sum();
                epsilon = epsilon.max(e);
            }
        }
        let modal_t = modal.iter().map(|m| m.transpose()).collect();
        let parametric = Parametric {
            modal,
            modal_t,
            factors,
            dropped: bl.phi.norm_squared() * self.dropped,
        };
        (parametric, epsilon)
    }
}

/// `K(t)` and `f(t)` at every node of `panels` panels, projected on the blocks' modes; `None`
/// if `K(t)` couples two blocks somewhere (the caller merges them).
struct Sampled {
    /// `[panel][block]` → `Φᵀ f`, `n_b × (D + 1)`, nodes in the order of `Cheb::x`.
    g: Vec<Vec<DMatrix<f64>>>,
    /// `[block]` → its `K(t)`.
    k: Vec<Parametric>,
    epsilon: f64,
}

#[allow(clippy::too_many_arguments)]
fn sample(
    parametric: &dyn Fn(f64) -> DMatrix<f64>,
    forcing: &dyn Fn(f64) -> DVector<f64>,
    n: usize,
    blocks: &[Block],
    block_of: &[usize],
    cheb: &Cheb,
    t0: f64,
    h: f64,
    panels: usize,
    extra: &mut Vec<(usize, usize)>,
) -> Result<Option<Sampled>, PerturbationError> {
    let d = cheb.d;
    let nd = d + 1;
    let mut gs = Vec::with_capacity(panels);
    let mut spans: Vec<Span> = blocks.iter().map(|_| Span::default()).collect();
    let ranges: Option<Vec<(usize, usize)>> = blocks
        .iter()
        .map(|bl| {
            let a = bl.idx[0];
            bl.idx
                .iter()
                .enumerate()
                .all(|(k, &i)| i == a + k)
                .then_some((a, a + bl.idx.len()))
        })
        .collect();
    for p in 0..panels {
        let c = t0 + h * (2 * p + 1) as f64;
        let mut gp: Vec<DMatrix<f64>> = blocks
            .iter()
            .map(|bl| DMatrix::zeros(bl.idx.len(), nd))
            .collect();
        for span in &mut spans {
            span.coef.push(vec![Vec::new(); nd]);
        }
        // Nodes in increasing time (x from −1 up), so an error names the first bad time.
        for j in (0..=d).rev() {
            let t = if j == d {
                t0 + h * (2 * p) as f64
            } else if j == 0 {
                t0 + h * (2 * p + 2) as f64
            } else {
                c + h * cheb.x[j]
            };
            let f = forcing(t);
            check_dim("the forcing f(t)", f.shape(), (n, 1))?;
            if let Some(i) = f.iter().position(|x| !x.is_finite()) {
                return Err(PerturbationError::NonFiniteForcing { t, coordinate: i });
            }
            let kt = eval_parametric(parametric, t, n)?;
            // Coupling outside the blocks: for blocks of consecutive coordinates (the 3-RPR
            // chains) a scan of each column above and below its block, else entry by entry.
            let outside_zero = ranges.as_ref().is_some_and(|ranges| {
                (0..n).all(|s| {
                    let (a, b) = ranges[block_of[s]];
                    let col = &kt.as_slice()[s * n..(s + 1) * n];
                    col[..a].iter().chain(&col[b..]).all(|&v| v == 0.0)
                })
            });
            if !outside_zero {
                for s in 0..n {
                    for r in 0..n {
                        if block_of[r] != block_of[s] && kt[(r, s)] != 0.0 {
                            extra.push((r, s));
                        }
                    }
                }
            }
            if !extra.is_empty() {
                return Ok(None);
            }
            for (bi, bl) in blocks.iter().enumerate() {
                let nb = bl.idx.len();
                let kb = DMatrix::from_fn(nb, nb, |r, s| kt[(bl.idx[r], bl.idx[s])]);
                spans[bi].coef[p][j] = spans[bi].add(&kb);
                let fb = DVector::from_fn(nb, |r, _| f[bl.idx[r]]);
                gp[bi].set_column(j, &(bl.phi.tr_mul(&fb)));
            }
        }
        gs.push(gp);
    }
    let mut epsilon: f64 = 0.0;
    let mut k = Vec::with_capacity(blocks.len());
    for (span, bl) in spans.into_iter().zip(blocks) {
        let (par, e) = span.modal(bl, nd);
        epsilon = epsilon.max(e);
        k.push(par);
    }
    Ok(Some(Sampled { g: gs, k, epsilon }))
}

/// The scheme's entry: [`super::solve_matrices`] with [`super::Scheme::Chebyshev`].
#[allow(clippy::too_many_arguments)]
pub(super) fn solve(
    mass: &DMatrix<f64>,
    stiffness: &DMatrix<f64>,
    parametric: &dyn Fn(f64) -> DMatrix<f64>,
    forcing: &dyn Fn(f64) -> DVector<f64>,
    q0: &DVector<f64>,
    qd0: &DVector<f64>,
    times: &[f64],
    options: &PerturbationOptions,
) -> Result<PerturbationSolution<DVector<f64>>, PerturbationError> {
    let (n, m, k0) = validate_problem(mass, stiffness, q0, qd0, times, options)?;
    let cheb = Cheb::new(options.degree);
    let t0 = times[0];
    let span = times[times.len() - 1] - t0;
    // Coupling from M and K0; K(t)'s pattern is added as it is sampled. The blocks' modes are
    // computed again only when that pattern merges blocks.
    let layout = |pairs: &[(usize, usize)]| {
        let coupled = |i: usize, j: usize| {
            m[(i, j)] != 0.0
                || k0[(i, j)] != 0.0
                || m[(j, i)] != 0.0
                || k0[(j, i)] != 0.0
                || pairs
                    .iter()
                    .any(|&(a, b)| (a, b) == (i, j) || (b, a) == (i, j))
        };
        let groups = components(n, &coupled);
        let bl = blocks(&m, &k0, &groups, q0, qd0)?;
        let mut block_of = vec![0; n];
        for (b, g) in groups.iter().enumerate() {
            for &i in g {
                block_of[i] = b;
            }
        }
        Ok::<_, PerturbationError>((bl, block_of))
    };
    let mut extra: Vec<(usize, usize)> = Vec::new();
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    let (mut bl, mut block_of) = layout(&pairs)?;
    let mut panels = 1usize;
    loop {
        let h = 0.5 * span / panels as f64;
        let Some(sampled) = sample(
            parametric, forcing, n, &bl, &block_of, &cheb, t0, h, panels, &mut extra,
        )?
        else {
            pairs.append(&mut extra);
            (bl, block_of) = layout(&pairs)?;
            continue;
        };
        let run = Run {
            cheb: &cheb,
            blocks: &bl,
            sampled: &sampled,
            h,
            panels,
            n,
        };
        let refine = panels * 2 <= options.max_panels && span > 0.0;
        // Forcing and K(t) not resolved: refine before solving anything.
        if refine && !run.inputs_resolved(options.tol) {
            panels *= 2;
            continue;
        }
        let Some(mut sol) = run.series(times, options, refine)? else {
            panels *= 2;
            continue;
        };
        if span == 0.0 {
            sol.qd = vec![qd0.clone(); times.len()];
        }
        if sol.interpolation > options.tol * sol.scale && span > 0.0 {
            return Err(PerturbationError::Unresolved {
                panels,
                interpolation: sol.interpolation,
                scale: sol.scale,
                tol: options.tol,
            });
        }
        return Ok(sol);
    }
}
/// One attempt at a given number of panels.
struct Run<'a> {
    cheb: &'a Cheb,
    blocks: &'a [Block],
    sampled: &'a Sampled,
    h: f64,
    panels: usize,
    n: usize,
}

/// The Chebyshev coefficients of some (mode, slot) pairs `l·S + s` of one block, stored
/// only for the pairs written: an order's amplitudes while they are built, and the orders'
/// sum. Order 0 writes a slow and an own slot per mode, 64 of 1 056 pairs for a 32-mode block,
/// so a dense store would be mostly zeros to clear and to scan.
struct PairRows {
    nd: usize,
    /// `pair` → its row in `data`, `u32::MAX` when not written.
    pos: Vec<u32>,
    /// The pairs written, in the order they were first written.
    pairs: Vec<usize>,
    data: Vec<C>,
}

impl PairRows {
    fn new(npairs: usize, nd: usize) -> Self {
        PairRows {
            nd,
            pos: vec![u32::MAX; npairs],
            pairs: Vec::new(),
            data: Vec::new(),
        }
    }

    /// The row of `pair`, zero when first asked for.
    fn row_mut(&mut self, pair: usize) -> &mut [C] {
        let nd = self.nd;
        let mut at = self.pos[pair];
        if at == u32::MAX {
            at = self.pairs.len() as u32;
            self.pos[pair] = at;
            self.pairs.push(pair);
            self.data.resize(self.data.len() + nd, C::new(0.0, 0.0));
        }
        let a = at as usize * nd;
        &mut self.data[a..a + nd]
    }

    fn row(&self, pair: usize) -> Option<&[C]> {
        let at = self.pos[pair];
        (at != u32::MAX).then(|| &self.data[at as usize * self.nd..(at as usize + 1) * self.nd])
    }

    /// The written pairs that are not zero, ascending.
    fn live(&self) -> Vec<usize> {
        let mut out: Vec<usize> = self
            .pairs
            .iter()
            .copied()
            .filter(|&pr| {
                self.row(pr)
                    .is_some_and(|r| r.iter().any(|c| *c != C::new(0.0, 0.0)))
            })
            .collect();
        out.sort_unstable();
        out
    }

    /// Forgets every row, keeping the storage.
    fn clear(&mut self) {
        for &pr in &self.pairs {
            self.pos[pr] = u32::MAX;
        }
        self.pairs.clear();
        self.data.clear();
    }
}

/// Some (mode, slot) pairs of one panel and block as real rows: row `2q` (real part) and
/// `2q + 1` (imaginary part) belong to pair `pairs[q] = l·S + s`, ascending; the columns are
/// nodes or coefficients. Only the pairs that are not zero are kept, so an order whose
/// amplitudes are few (order 0: a slow and an own slot per mode, 64 of 1 056 pairs for a
/// 32-mode block) costs what they do.
struct Rows {
    pairs: Vec<usize>,
    values: DMatrix<f64>,
}

/// One order of one block on one panel at the nodes, for the next order's forcing.
struct Nodes {
    /// The live amplitudes at the nodes.
    rows: Rows,
    /// The largest `‖η‖₂` over the nodes.
    eta_norm: f64,
}

/// Rows `2k` and `2k + 1` (a pair's real and imaginary parts) of `m` for each `k` of `at`.
fn pair_rows(m: &DMatrix<f64>, at: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(2 * at.len(), m.ncols(), |r, j| {
        m[(2 * at[r / 2] + r % 2, j)]
    })
}

/// The amplitudes of `pairs` (all written) as real rows by coefficients, for transforms by
/// one matrix product.
fn rows_of(amp: &PairRows, pairs: &[usize], nd: usize) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(2 * pairs.len(), nd);
    for (q, &pr) in pairs.iter().enumerate() {
        if let Some(row) = amp.row(pr) {
            for (k, a) in row.iter().enumerate() {
                out[(2 * q, k)] = a.re;
                out[(2 * q + 1, k)] = a.im;
            }
        }
    }
    out
}

impl Run<'_> {
    /// Whether the interpolants of `Φᵀf` and `ΦᵀKΦ` have tails below `tol` of their size.
    fn inputs_resolved(&self, tol: f64) -> bool {
        let mut gmax: f64 = 0.0;
        let mut gtail: f64 = 0.0;
        let mut bmax: f64 = 0.0;
        let mut btail: f64 = 0.0;
        let d = self.cheb.d;
        let nd = d + 1;
        for p in 0..self.panels {
            for (bi, bl) in self.blocks.iter().enumerate() {
                let nb = bl.idx.len();
                let g = &self.sampled.g[p][bi];
                let gc = g * &self.cheb.v2c_t;
                gmax = gmax.max(g.amax());
                for l in 0..nb {
                    gtail = gtail.max(gc[(l, d)].abs() + gc[(l, d - 1)].abs());
                }
                // Entry (l, i) of Φᵀ K Φ at node j is Σ_a c_a[j] (Φᵀ K_a Φ)[l, i].
                let par = &self.sampled.k[bi];
                let f = &par.factors[p];
                let fc = f * &self.cheb.v2c_t;
                let rank = par.modal.len();
                for i in 0..nb {
                    for l in 0..nb {
                        let entry = |a: usize| par.modal[a][(l, i)];
                        let top: f64 = (0..rank).map(|a| fc[(a, d)] * entry(a)).sum();
                        let next: f64 = (0..rank).map(|a| fc[(a, d - 1)] * entry(a)).sum();
                        btail = btail.max(top.abs() + next.abs());
                        for j in 0..nd {
                            let v: f64 = (0..rank).map(|a| f[(a, j)] * entry(a)).sum();
                            bmax = bmax.max(v.abs());
                        }
                    }
                }
            }
        }
        gtail <= tol * gmax && btail <= tol * bmax
    }

    /// The slots of a block: slot 0 is slow; then the fast modes (`ω h ≥ Θ`).
    fn slots(&self, bl: &Block) -> (Vec<f64>, Vec<Option<usize>>) {
        let mut mu = vec![0.0];
        let mut slot_of = vec![None; bl.omega.len()];
        for (l, &w) in bl.omega.iter().enumerate() {
            if w * self.h >= THETA {
                slot_of[l] = Some(mu.len());
                mu.push(w * self.h);
            }
        }
        (mu, slot_of)
    }

    /// The forcing of the next order, `−h² Φᵀ K Φ η`, at the nodes of panel `p` from the
    /// previous order's live amplitudes at the nodes. One matrix product per node while most
    /// pairs are live; otherwise only the live amplitudes are multiplied (order 1, whose
    /// source, order 0, lives in slot 0 and each mode's own slot). The result keeps the pairs
    /// that are not zero.
    fn forcing(&self, prev: &Nodes, p: usize, bi: usize, nb: usize, ns: usize) -> Rows {
        let nd = self.cheb.d + 1;
        let rows = 2 * nb * ns;
        let par = &self.sampled.k[bi];
        let rank = par.modal.len();
        let empty = Rows {
            pairs: Vec::new(),
            values: DMatrix::zeros(0, nd),
        };
        if rank == 0 || prev.rows.pairs.is_empty() {
            return empty;
        }
        let mut g = DMatrix::<f64>::zeros(rows, nd);
        let f = &par.factors[p];
        let h2 = self.h * self.h;
        let live = prev.rows.pairs.len();
        let dense = 4 * live >= nb * ns;
        let pick = |a: usize| {
            if dense {
                &par.modal_t[a]
            } else {
                &par.modal[a]
            }
        };
        let mut bj = DMatrix::<f64>::zeros(nb, nb);
        let mut full = if dense { vec![0.0; rows] } else { Vec::new() };
        let pv = &prev.rows.values;
        let gs = g.as_mut_slice();
        for j in 0..nd {
            let (b, alpha) = if rank == 1 {
                (pick(0), -h2 * f[(0, j)])
            } else {
                bj.fill(0.0);
                for a in 0..rank {
                    add_scaled(&mut bj, f[(a, j)], pick(a));
                }
                (&bj, -h2)
            };
            if alpha == 0.0 {
                continue;
            }
            let col_out = &mut gs[j * rows..(j + 1) * rows];
            if dense {
                for (q, &pair) in prev.rows.pairs.iter().enumerate() {
                    full[2 * pair] = pv[(2 * q, j)];
                    full[2 * pair + 1] = pv[(2 * q + 1, j)];
                }
                let x = DMatrixView::from_slice(&full, 2 * ns, nb);
                let mut y = DMatrixViewMut::from_slice(col_out, 2 * ns, nb);
                y.gemm(alpha, &x, b, 0.0);
            } else {
                let bs = b.as_slice();
                for (q, &pair) in prev.rows.pairs.iter().enumerate() {
                    let (i, s) = (pair / ns, pair % ns);
                    let column = &bs[i * nb..(i + 1) * nb];
                    for c in 0..2 {
                        let x = alpha * pv[(2 * q + c, j)];
                        if x == 0.0 {
                            continue;
                        }
                        for (l, bli) in column.iter().enumerate() {
                            col_out[2 * (l * ns + s) + c] += x * bli;
                        }
                    }
                }
            }
        }
        let pairs: Vec<usize> = (0..nb * ns)
            .filter(|&pr| (0..nd).any(|j| g[(2 * pr, j)] != 0.0 || g[(2 * pr + 1, j)] != 0.0))
            .collect();
        Rows {
            values: pair_rows(&g, &pairs),
            pairs,
        }
    }

    /// The orders on these panels; `None` when `refine` is allowed and the interpolation bound
    /// so far exceeds half the tolerance (more panels are needed).
    fn series(
        &self,
        times: &[f64],
        options: &PerturbationOptions,
        refine: bool,
    ) -> Result<Option<PerturbationSolution<DVector<f64>>>, PerturbationError> {
        let d = self.cheb.d;
        let nd = d + 1;
        let h = self.h;
        let slots: Vec<(Vec<f64>, Vec<Option<usize>>)> =
            self.blocks.iter().map(|b| self.slots(b)).collect();
        // exp(iμ_s x_j) per block, slot, node.
        let phase: Vec<Vec<Vec<C>>> = slots
            .iter()
            .map(|(mu, _)| {
                mu.iter()
                    .map(|&m| {
                        self.cheb
                            .x
                            .iter()
                            .map(|&x| C::from_polar(1.0, m * x))
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let pairs_of = |bi: usize| self.blocks[bi].idx.len() * slots[bi].0.len();
        let mut total: Vec<Vec<PairRows>> = (0..self.panels)
            .map(|_| {
                (0..self.blocks.len())
                    .map(|bi| PairRows::new(pairs_of(bi), nd))
                    .collect()
            })
            .collect();
        // One order's amplitudes of a block while they are built; cleared after each use.
        let mut amp_buf: Vec<PairRows> = (0..self.blocks.len())
            .map(|bi| PairRows::new(pairs_of(bi), nd))
            .collect();
        // The previous order at the nodes, [panel][block].
        let mut prev: Vec<Vec<Nodes>> = Vec::new();
        // Running node values of the physical sum, [panel][block] n_b × nodes.
        let mut node_total: Vec<Vec<DMatrix<f64>>> = (0..self.panels)
            .map(|_| {
                self.blocks
                    .iter()
                    .map(|b| DMatrix::zeros(b.idx.len(), nd))
                    .collect()
            })
            .collect();
        let span_tau = 2.0 * self.panels as f64;
        let mut terms = Vec::new();
        let mut interp_terms = Vec::new();
        let mut pruned_total: f64 = 0.0;
        let mut pc = vec![C::new(0.0, 0.0); nd];
        let mut vals = vec![C::new(0.0, 0.0); nd];
        let mut k = 0usize;
        loop {
            let mut size: f64 = 0.0;
            // What leaving out small forcing pairs may cost this order (see `prune`): a
            // share of the tolerance that halves with each order, so all orders together
            // take at most `PRUNE_SHARE` of it.
            let budget = if options.prune && k >= 1 {
                let scale_now = node_total
                    .iter()
                    .flat_map(|p| p.iter().map(|m| m.amax()))
                    .fold(0.0_f64, f64::max);
                PRUNE_SHARE * 0.5f64.powi(k as i32) * options.tol * scale_now / self.panels as f64
            } else {
                0.0
            };
            let mut pruned: Vec<f64> = vec![0.0; self.blocks.len()];
            let mut interp: f64 = 0.0;
            let mut cur: Vec<Vec<Nodes>> = Vec::with_capacity(self.panels);
            // Per block: end value and τ-rate of every mode, carried from panel to panel.
            let mut carry: Vec<Vec<(f64, f64)>> = self
                .blocks
                .iter()
                .map(|b| {
                    (0..b.idx.len())
                        .map(|l| {
                            if k == 0 {
                                (b.eta0[l], b.etad0[l])
                            } else {
                                (0.0, 0.0)
                            }
                        })
                        .collect()
                })
                .collect();
            // Per block and mode: the largest forcing tail over the panels, and the direct
            // truncation errors summed over them.
            let mut ftail: Vec<Vec<f64>> =
                self.blocks.iter().map(|b| vec![0.0; b.idx.len()]).collect();
            let mut direct: Vec<Vec<f64>> = ftail.clone();
            // Per block and mode: the largest |η_l| of this order over all nodes.
            let mut eta_max: Vec<Vec<f64>> = ftail.clone();
            for p in 0..self.panels {
                let mut cur_p = Vec::with_capacity(self.blocks.len());
                for (bi, bl) in self.blocks.iter().enumerate() {
                    let nb = bl.idx.len();
                    let (mu, slot_of) = &slots[bi];
                    let ns = mu.len();
                    // The forcing of every live (mode, slot) pair at the nodes, τ units (h² g),
                    // as rows (real, imaginary) by nodes, and their coefficients.
                    let (forced, rank_err) = if k == 0 {
                        let g = &self.sampled.g[p][bi];
                        let pairs: Vec<usize> = (0..nb)
                            .filter(|&l| g.row(l).iter().any(|&v| v != 0.0))
                            .map(|l| l * ns)
                            .collect();
                        let values = DMatrix::from_fn(2 * pairs.len(), nd, |r, j| {
                            if r % 2 == 0 {
                                h * h * g[(pairs[r / 2] / ns, j)]
                            } else {
                                0.0
                            }
                        });
                        (Rows { pairs, values }, 0.0)
                    } else {
                        let pn = &prev[p][bi];
                        let err = h * h * self.sampled.k[bi].dropped * pn.eta_norm;
                        let (rows, dropped) =
                            self.prune(self.forcing(pn, p, bi, nb, ns), bl, ns, budget);
                        pruned[bi] += dropped;
                        (rows, err)
                    };
                    let gc = &forced.values * &self.cheb.v2c_t;
                    let amp = &mut amp_buf[bi];
                    let mut ft = vec![0.0_f64; nb];
                    for (q, &pair) in forced.pairs.iter().enumerate() {
                        let (l, s) = (pair / ns, pair % ns);
                        for kk in 0..nd {
                            pc[kk] = C::new(gc[(2 * q, kk)], gc[(2 * q + 1, kk)]);
                            vals[kk] =
                                C::new(forced.values[(2 * q, kk)], forced.values[(2 * q + 1, kk)]);
                        }
                        ft[l] = ft[l].max(tail(&pc));
                        let w = bl.omega[l] * h;
                        let dir = self.respond(&pc, &vals, w, mu[s], s, slot_of[l], amp, l, ns);
                        direct[bi][l] += dir;
                    }
                    for l in 0..nb {
                        ftail[bi][l] = ftail[bi][l].max(ft[l] + rank_err);
                    }
                    // Homogeneous parts: match value and rate at τ = −1.
                    for l in 0..nb {
                        let w = bl.omega[l] * h;
                        let (y0, v0) = carry[bi][l];
                        let own = l * ns + slot_of[l].unwrap_or(0);
                        let (mut yp, mut vp) = (0.0, 0.0);
                        for (s, &m) in mu.iter().enumerate() {
                            let Some(a) = amp.row(l * ns + s) else {
                                continue;
                            };
                            let (av, ad) = ends(a, false);
                            let e = C::from_polar(1.0, -m);
                            yp += (av * e).re;
                            vp += ((ad + C::new(0.0, m) * av) * e).re;
                        }
                        let yy = y0 - yp;
                        let vv = v0 * h - vp;
                        match slot_of[l] {
                            _ if yy == 0.0 && vv == 0.0 => {}
                            Some(_) => {
                                let cst = C::new(yy, -vv / w) * C::from_polar(1.0, w);
                                amp.row_mut(own)[0] += cst;
                            }
                            None => {
                                let vals: Vec<C> = self
                                    .cheb
                                    .x
                                    .iter()
                                    .map(|&x| {
                                        let u = x + 1.0;
                                        let sw = if w > 0.0 { (w * u).sin() / w } else { u };
                                        C::new(yy * (w * u).cos() + vv * sw, 0.0)
                                    })
                                    .collect();
                                let c = self.cheb.coeffs(&vals);
                                for (a, ck) in amp.row_mut(own).iter_mut().zip(&c) {
                                    *a += ck;
                                }
                            }
                        }
                        // End value and rate, carried to the next panel.
                        let (mut ye, mut ve) = (0.0, 0.0);
                        for (s, &m) in mu.iter().enumerate() {
                            let Some(a) = amp.row(l * ns + s) else {
                                continue;
                            };
                            let (av, ad) = ends(a, true);
                            let e = C::from_polar(1.0, m);
                            ye += (av * e).re;
                            ve += ((ad + C::new(0.0, m) * av) * e).re;
                        }
                        carry[bi][l] = (ye, ve / h);
                    }
                    // The live amplitudes' node values (one product) for the next order and
                    // the running physical sum; the buffer is cleared for the next use.
                    let pairs = amp.live();
                    let coeffs = rows_of(amp, &pairs, nd);
                    let values = &coeffs * &self.cheb.c2v_t;
                    let mut eta = DMatrix::<f64>::zeros(nb, nd);
                    for (q, &pair) in pairs.iter().enumerate() {
                        let (l, s) = (pair / ns, pair % ns);
                        for (j, e) in phase[bi][s].iter().enumerate() {
                            eta[(l, j)] +=
                                values[(2 * q, j)] * e.re - values[(2 * q + 1, j)] * e.im;
                        }
                    }
                    let eta_norm = eta.column_iter().map(|c| c.norm()).fold(0.0, f64::max);
                    for (l, em) in eta_max[bi].iter_mut().enumerate() {
                        *em = eta.row(l).iter().fold(*em, |m, v| m.max(v.abs()));
                    }
                    let phys = &bl.phi * eta;
                    size = size.max(phys.amax());
                    node_total[p][bi] += phys;
                    let tot = &mut total[p][bi];
                    for &pair in &pairs {
                        if let Some(a) = amp.row(pair) {
                            for (t, a) in tot.row_mut(pair).iter_mut().zip(a) {
                                *t += a;
                            }
                        }
                    }
                    amp.clear();
                    cur_p.push(Nodes {
                        rows: Rows { pairs, values },
                        eta_norm,
                    });
                }
                cur.push(cur_p);
            }
            // The interpolation bound of this order, in q units.
            for (bi, bl) in self.blocks.iter().enumerate() {
                let nb = bl.idx.len();
                let e: Vec<f64> = (0..nb)
                    .map(|l| {
                        let w = bl.omega[l] * h;
                        ftail[bi][l] * duhamel(span_tau, w) + direct[bi][l]
                    })
                    .collect();
                for i in 0..nb {
                    let b: f64 = (0..nb).map(|l| bl.phi[(i, l)].abs() * e[l]).sum();
                    interp = interp.max(b + pruned[bi]);
                }
            }
            let next_bound = self.next_order_bound(&eta_max, &cur, span_tau * h);
            pruned_total += pruned.iter().copied().fold(0.0, f64::max);
            prev = cur;
            let scale = node_total
                .iter()
                .flat_map(|p| p.iter().map(|m| m.amax()))
                .fold(0.0_f64, f64::max);
            terms.push(size);
            interp_terms.push(interp);
            if refine && interp_terms.iter().sum::<f64>() > 0.5 * options.tol * scale {
                return Ok(None);
            }
            if !size.is_finite() {
                return Err(PerturbationError::NotConverged {
                    order: k,
                    term: size,
                    scale,
                    tol: options.tol,
                    epsilon: self.sampled.epsilon,
                    reason: "the term overflowed",
                });
            }
            // Stop when the next order is bounded below the tolerance, or (the estimate when
            // that bound is loose) when this order already is.
            let (done, truncation) = match options.fixed_order {
                Some(kf) => (k >= kf, size),
                None if next_bound <= options.tol * scale => (true, next_bound),
                None => (k >= 1 && size <= options.tol * scale, size),
            };
            if done {
                return Ok(Some(self.output(
                    times,
                    &total,
                    &slots,
                    terms,
                    interp_terms,
                    scale,
                    k,
                    (truncation, next_bound, pruned_total),
                )));
            }
            let reason = if options.fixed_order.is_some() {
                None
            } else if k >= options.max_order {
                Some("max_order reached")
            } else if k >= 2 && size > 1e3 * scale {
                Some("its terms grow beyond a thousand times the solution")
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(PerturbationError::NotConverged {
                    order: k,
                    term: size,
                    scale,
                    tol: options.tol,
                    epsilon: self.sampled.epsilon,
                    reason,
                });
            }
            k += 1;
        }
    }

    /// Leaves out of an order's forcing the (mode, slot) pairs whose whole effect on `q` is
    /// bounded, together, by `budget`, smallest first, and returns that bound. A pair's
    /// response from rest is at most `min(2P/w, 2P²) max|g|` in `η_l` (Duhamel's integral
    /// over the span of `2P` in τ units, `w = ω_l h`), and at most `max_i |Φ_il|` times that
    /// in `q`. At r = 32 most of order 1's 1 056 pairs per block are cross terms `K̃_li η_i`
    /// of a high mode `i` barely excited by a slow forcing, far below any tolerance: leaving
    /// them out saves their solves, transforms and output. The bound returned is added to the
    /// order's interpolation bound, so the error estimates still cover it.
    fn prune(&self, rows: Rows, bl: &Block, ns: usize, budget: f64) -> (Rows, f64) {
        if budget <= 0.0 || rows.pairs.is_empty() {
            return (rows, 0.0);
        }
        let span_tau = 2.0 * self.panels as f64;
        let nb = bl.idx.len();
        let phimax: Vec<f64> = (0..nb).map(|l| bl.phi.column(l).amax()).collect();
        let nd = rows.values.ncols();
        let mut effect: Vec<(f64, usize)> = rows
            .pairs
            .iter()
            .enumerate()
            .map(|(q, &pair)| {
                let l = pair / ns;
                let w = bl.omega[l] * self.h;
                let g = (0..nd)
                    .map(|j| rows.values[(2 * q, j)].powi(2) + rows.values[(2 * q + 1, j)].powi(2))
                    .fold(0.0, f64::max)
                    .sqrt();
                (phimax[l] * g * duhamel(span_tau, w), q)
            })
            .collect();
        effect.retain(|e| e.0 <= budget);
        effect.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut dropped = 0.0;
        let mut drop = vec![false; rows.pairs.len()];
        for &(e, q) in &effect {
            if dropped + e > budget {
                break;
            }
            dropped += e;
            drop[q] = true;
        }
        if dropped == 0.0 {
            return (rows, 0.0);
        }
        let keep: Vec<usize> = (0..rows.pairs.len()).filter(|&q| !drop[q]).collect();
        let kept = Rows {
            values: pair_rows(&rows.values, &keep),
            pairs: keep.iter().map(|&q| rows.pairs[q]).collect(),
        };
        (kept, dropped)
    }

    /// A bound on the size (max norm of `q`) of the order after the one whose node values are
    /// `cur`, from Duhamel's integral: that order's mode `l` starts from rest under the forcing
    /// `g_l = −Σ_a c_a(t) Σ_i (Φᵀ K_a Φ)_{li} η_i`, so `|η_l| ≤ min(T/ω_l, T²/2) max|g_l|` over a
    /// span `T`, and `max|g_l| ≤ Σ_a max|c_a| Σ_i |(Φᵀ K_a Φ)_{li}| max|η_i|` (plus the part of
    /// `K(t)` Gram–Schmidt dropped). The maxima are taken over the nodes. It lets the series
    /// stop before computing a term that cannot matter, which a test on the last term's size
    /// cannot do.
    fn next_order_bound(&self, eta_max: &[Vec<f64>], cur: &[Vec<Nodes>], span: f64) -> f64 {
        let mut bound: f64 = 0.0;
        for (bi, bl) in self.blocks.iter().enumerate() {
            let nb = bl.idx.len();
            let par = &self.sampled.k[bi];
            let cmax: Vec<f64> = (0..par.modal.len())
                .map(|a| {
                    par.factors
                        .iter()
                        .map(|f| f.row(a).amax())
                        .fold(0.0, f64::max)
                })
                .collect();
            let norm = cur.iter().map(|p| p[bi].eta_norm).fold(0.0, f64::max);
            let modal_bound: Vec<f64> = (0..nb)
                .map(|l| {
                    let g: f64 = par
                        .modal
                        .iter()
                        .zip(&cmax)
                        .map(|(k, c)| {
                            c * (0..nb)
                                .map(|i| k[(l, i)].abs() * eta_max[bi][i])
                                .sum::<f64>()
                        })
                        .sum::<f64>()
                        + par.dropped * norm;
                    g * duhamel(span, bl.omega[l])
                })
                .collect();
            for i in 0..nb {
                let b: f64 = (0..nb).map(|l| bl.phi[(i, l)].abs() * modal_bound[l]).sum();
                bound = bound.max(b);
            }
        }
        bound
    }

    /// Adds the particular response of mode `l` (`w = ω_l h`) to the forcing `P e^{iμτ}` (`pc`
    /// its coefficients, `vals` its node values) of slot `s` into `amp`; returns what
    /// truncating to degree `D` dropped (a bound on the error it makes in `η_l`).
    #[allow(clippy::too_many_arguments)]
    fn respond(
        &self,
        pc: &[C],
        vals: &[C],
        w: f64,
        mu: f64,
        s: usize,
        own: Option<usize>,
        amp: &mut PairRows,
        l: usize,
        ns: usize,
    ) -> f64 {
        let nd = self.cheb.d + 1;
        let nu1 = mu - w;
        let nu2 = mu + w;
        let mut add = |slot: usize, c: &[C], factor: C| {
            for (a, ck) in amp.row_mut(l * ns + slot).iter_mut().zip(&c[..nd]) {
                *a += ck * factor;
            }
        };
        let one = C::new(1.0, 0.0);
        if nu1.abs() >= THETA && nu2.abs() >= THETA {
            let v = solve1(pc, nu1);
            let q = solve1(&v, nu2);
            add(s, &q, one);
            return 0.0;
        }
        // Fold a slow exponential e^{iνx} into the polynomial.
        let absorbed = |nu: f64| -> Vec<C> {
            let v: Vec<C> = vals
                .iter()
                .zip(&self.cheb.x)
                .map(|(v, &x)| v * C::from_polar(1.0, nu * x))
                .collect();
            self.cheb.coeffs(&v)
        };
        if let Some(sl) = own {
            // Near resonance: e^{iwτ} ∫ e^{iν₁σ} P dσ / 2iw at the own frequency, and the
            // ν₂ part by back-substitution.
            let a = absorbed(nu1);
            let j = integ(&a);
            let inv = C::new(0.0, -0.5 / w); // 1/(2iw)
            add(sl, &j[..nd], inv);
            let u = solve1(pc, nu2);
            add(s, &u, -inv);
            let folded = if nu1 != 0.0 { 2.0 * tail(&a) } else { 0.0 };
            return (j[nd].norm() + folded) * 0.5 / w;
        }
        // A slow mode forced slowly: y'' + w² y = G from rest, by Σ (−w²)^k I^{2k+2} G.
        let g = absorbed(mu);
        let mut term = integ(&integ(&g));
        let mut y = term.clone();
        for _ in 0..80 {
            term = integ(&integ(&term));
            for t in term.iter_mut() {
                *t *= -w * w;
            }
            let tm = term.iter().map(|c| c.norm()).fold(0.0, f64::max);
            if y.len() < term.len() {
                y.resize(term.len(), C::new(0.0, 0.0));
            }
            for (a, b) in y.iter_mut().zip(&term) {
                *a += b;
            }
            if tm <= 1e-18 * y.iter().map(|c| c.norm()).fold(0.0, f64::max) {
                break;
            }
        }
        let dropped: f64 = y[nd..].iter().map(|c| c.norm()).sum();
        add(0, &y[..nd], one);
        // The slot-0 value is the real part: Re(G-response) is the response to Re G.
        dropped + if mu != 0.0 { 2.0 * tail(&g) } else { 0.0 }
    }

    /// `q` and `q̇` at the output times from the summed amplitudes: per panel and block, every
    /// amplitude and its τ-derivative at the panel's output times by two matrix products, the
    /// modal sums with their phases, then `Φ η`.
    #[allow(clippy::too_many_arguments)]
    fn output(
        &self,
        times: &[f64],
        total: &[Vec<PairRows>],
        slots: &[(Vec<f64>, Vec<Option<usize>>)],
        terms: Vec<f64>,
        interp_terms: Vec<f64>,
        node_scale: f64,
        order: usize,
        (truncation, next_order_bound, pruned): (f64, f64, f64),
    ) -> PerturbationSolution<DVector<f64>> {
        let d = self.cheb.d;
        let nd = d + 1;
        let h = self.h;
        let t0 = times[0];
        let n = self.n;
        let mut q = vec![DVector::zeros(n); times.len()];
        let mut qd = vec![DVector::zeros(n); times.len()];
        // Output times per panel.
        let mut by_panel: Vec<Vec<usize>> = vec![Vec::new(); self.panels];
        for (i, &t) in times.iter().enumerate() {
            let p = if h > 0.0 {
                (((t - t0) / (2.0 * h)).floor().max(0.0) as usize).min(self.panels - 1)
            } else {
                0
            };
            by_panel[p].push(i);
        }
        for (p, idx) in by_panel.iter().enumerate() {
            if idx.is_empty() {
                continue;
            }
            let c = t0 + h * (2 * p + 1) as f64;
            let tau: Vec<f64> = idx
                .iter()
                .map(|&i| {
                    if h > 0.0 {
                        ((times[i] - c) / h).clamp(-1.0, 1.0)
                    } else {
                        -1.0
                    }
                })
                .collect();
            let nt = tau.len();
            // T_k(τ_i) and T_k'(τ_i), (D+1) × n_t.
            let mut tm = DMatrix::<f64>::zeros(nd, nt);
            let mut dtm = DMatrix::<f64>::zeros(nd, nt);
            for (col, &x) in tau.iter().enumerate() {
                tm[(0, col)] = 1.0;
                if nd > 1 {
                    tm[(1, col)] = x;
                    dtm[(1, col)] = 1.0;
                }
                for kk in 2..nd {
                    tm[(kk, col)] = 2.0 * x * tm[(kk - 1, col)] - tm[(kk - 2, col)];
                    dtm[(kk, col)] =
                        2.0 * tm[(kk - 1, col)] + 2.0 * x * dtm[(kk - 1, col)] - dtm[(kk - 2, col)];
                }
            }
            for (bi, bl) in self.blocks.iter().enumerate() {
                let nb = bl.idx.len();
                let (mu, _) = &slots[bi];
                let ns = mu.len();
                let tot = &total[p][bi];
                let pairs = tot.live();
                let coeffs = rows_of(tot, &pairs, nd);
                let vals = &coeffs * &tm;
                let dvals = &coeffs * &dtm;
                let mut eta = DMatrix::<f64>::zeros(nb, nt);
                let mut etad = DMatrix::<f64>::zeros(nb, nt);
                let mut slot_live = vec![false; ns];
                for &pair in &pairs {
                    slot_live[pair % ns] = true;
                }
                let mut e = vec![C::new(0.0, 0.0); ns];
                for (col, &x) in tau.iter().enumerate() {
                    for (s, &m) in mu.iter().enumerate() {
                        if slot_live[s] {
                            e[s] = C::from_polar(1.0, m * x);
                        }
                    }
                    for (q, &pair) in pairs.iter().enumerate() {
                        let (l, s) = (pair / ns, pair % ns);
                        let av = C::new(vals[(2 * q, col)], vals[(2 * q + 1, col)]);
                        let dv = C::new(dvals[(2 * q, col)], dvals[(2 * q + 1, col)]);
                        eta[(l, col)] += (av * e[s]).re;
                        etad[(l, col)] += ((dv + C::new(0.0, mu[s]) * av) * e[s]).re;
                    }
                }
                let qb = &bl.phi * eta;
                let qdb = &bl.phi * etad;
                for (col, &oi) in idx.iter().enumerate() {
                    for (i, &gi) in bl.idx.iter().enumerate() {
                        q[oi][gi] += qb[(i, col)];
                        if h > 0.0 {
                            qd[oi][gi] += qdb[(i, col)] / h;
                        }
                    }
                }
            }
        }
        let scale = q.iter().map(|v| v.amax()).fold(node_scale, f64::max);
        let mut frequencies: Vec<f64> = self.blocks.iter().flat_map(|b| b.omega.clone()).collect();
        frequencies.sort_by(f64::total_cmp);
        PerturbationSolution {
            times: times.to_vec(),
            q,
            qd,
            epsilon: self.sampled.epsilon,
            order,
            truncation,
            next_order_bound: Some(next_order_bound),
            interpolation: interp_terms.iter().sum(),
            pruned,
            interpolation_terms: interp_terms,
            terms,
            scale,
            frequencies,
            grid_step: 2.0 * h,
            grid_points: self.panels * nd,
            grid_error: None,
        }
    }
}
