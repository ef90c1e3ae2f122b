//! An independent Timoshenko finite-element model (cubic Lagrange elements for both `w` and
//! the section rotation, exact element integration, Richardson extrapolation of the h⁶
//! eigenvalue error) against the analytic clamped–clamped basis.

use flexdyn_runtime::basis::{FrequencyEquation, LinkProperties, timoshenko_p_roots};
use flexdyn_runtime::nalgebra::{DMatrix, SymmetricEigen};

/// 4-point Gauss–Legendre on [−1, 1], exact to degree 7 (tabulated, independent of the crate).
const GAUSS4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];
const XI: [f64; 4] = [-1.0, -1.0 / 3.0, 1.0 / 3.0, 1.0];

/// Cubic Lagrange shape functions and their ξ-derivatives at ξ.
fn lagrange(xi: f64) -> ([f64; 4], [f64; 4]) {
    let mut n = [0.0; 4];
    let mut dn = [0.0; 4];
    for a in 0..4 {
        let mut val = 1.0;
        let mut der = 0.0;
        for (b, &xb) in XI.iter().enumerate() {
            if b == a {
                continue;
            }
            let den = XI[a] - xb;
            // product rule: d/dξ Π (ξ−ξ_b)/den
            der = der * (xi - xb) / den + val / den;
            val *= (xi - xb) / den;
        }
        n[a] = val;
        dn[a] = der;
    }
    (n, dn)
}

/// The first `count` frequency parameters `p = ωL²√(ρA/EI)` of an `elements`-element model.
fn fe_p(link: &LinkProperties, elements: usize, count: usize) -> Vec<f64> {
    let nodes = 3 * elements + 1;
    let dofs = 2 * nodes;
    let mut k = DMatrix::<f64>::zeros(dofs, dofs);
    let mut m = DMatrix::<f64>::zeros(dofs, dofs);
    let h = link.length / elements as f64;
    let jac = h / 2.0;
    let (ei, kag, rho_a, rho_i) = (link.ei(), link.kag(), link.rho_a(), link.rho_i());
    for e in 0..elements {
        let base = 3 * e;
        for &(xi, w) in &GAUSS4 {
            let (n, dn) = lagrange(xi);
            let dx: [f64; 4] = std::array::from_fn(|a| dn[a] / jac);
            let wt = w * jac;
            for a in 0..4 {
                let (wa, ta) = (2 * (base + a), 2 * (base + a) + 1);
                for b in 0..4 {
                    let (wb, tb) = (2 * (base + b), 2 * (base + b) + 1);
                    // bending EI θ'θ'
                    k[(ta, tb)] += wt * ei * dx[a] * dx[b];
                    // shear KAG (w' − θ)(w' − θ)
                    k[(wa, wb)] += wt * kag * dx[a] * dx[b];
                    k[(wa, tb)] -= wt * kag * dx[a] * n[b];
                    k[(ta, wb)] -= wt * kag * n[a] * dx[b];
                    k[(ta, tb)] += wt * kag * n[a] * n[b];
                    m[(wa, wb)] += wt * rho_a * n[a] * n[b];
                    m[(ta, tb)] += wt * rho_i * n[a] * n[b];
                }
            }
        }
    }
    // Clamp both ends: drop w, θ of the first and last node.
    let keep: Vec<usize> = (2..dofs - 2).collect();
    let kr = k.select_rows(&keep).select_columns(&keep);
    let mr = m.select_rows(&keep).select_columns(&keep);
    let chol = mr.cholesky().expect("FE mass is SPD");
    let l = chol.l();
    let y = l.solve_lower_triangular(&kr).expect("triangular");
    let a = l
        .solve_lower_triangular(&y.transpose())
        .expect("triangular");
    let a = (&a + a.transpose()) * 0.5;
    let mut w2: Vec<f64> = SymmetricEigen::new(a).eigenvalues.iter().copied().collect();
    w2.sort_by(f64::total_cmp);
    let scale = link.length.powi(2) * (rho_a / ei).sqrt();
    w2.iter().take(count).map(|v| v.sqrt() * scale).collect()
}

/// Richardson extrapolation of the h⁶ error between `n` and `2n` elements.
fn fe_extrapolated(link: &LinkProperties, elements: usize, count: usize) -> Vec<f64> {
    let coarse = fe_p(link, elements, count);
    let fine = fe_p(link, 2 * elements, count);
    coarse
        .iter()
        .zip(&fine)
        .map(|(c, f)| (64.0 * f - c) / 63.0)
        .collect()
}

fn link_with_g(g: f64) -> LinkProperties {
    let mut link = LinkProperties::table1();
    link.shear_modulus = g;
    link
}

/// Relative differences between the analytic roots and the FE roots.
fn rel(analytic: &[f64], fe: &[f64]) -> Vec<f64> {
    analytic.iter().zip(fe).map(|(a, f)| (f - a) / a).collect()
}

/// First three frequencies: Richardson-extrapolated cubic FE (16 and 32 elements) against the
/// analytic roots of the full equation, to 1e-8 (the brief asks for 1e-6).
fn check_first_three(g: f64) {
    let link = link_with_g(g);
    let exact = timoshenko_p_roots(&link, 3, FrequencyEquation::Full).unwrap();
    let fe = fe_extrapolated(&link, 16, 3);
    // The paper's printed (3.15) is the truncated model's equation: the FE, which keeps the
    // full theory, must tell the two apart by far more than its own error.
    let printed = timoshenko_p_roots(&link, 3, FrequencyEquation::Truncated).unwrap();
    let (full, trunc) = (rel(&exact, &fe), rel(&printed, &fe));
    for (j, (d, t)) in full.iter().zip(&trunc).enumerate() {
        println!(
            "G = {g:e}, mode {}: FE vs full equation {d:+.1e}, FE vs printed (3.15) {t:+.2e}",
            j + 1
        );
        assert!(
            d.abs() < 1e-8,
            "G = {g}, mode {}: FE differs by {d:e}",
            j + 1
        );
        assert!(t.abs() > 1e3 * d.abs(), "mode {}: {t:e} vs {d:e}", j + 1);
    }
}

#[test]
fn fe_agrees_on_three_modes_g_2_6e9() {
    check_first_three(2.6e9);
}

#[test]
fn fe_agrees_on_three_modes_g_2_6e10() {
    check_first_three(2.6e10);
}

/// The FE itself converges as h⁶ (cubic elements): halving h divides the error by about 64.
/// Without this the agreement above could be luck.
#[test]
fn fe_converges_at_sixth_order() {
    let link = link_with_g(2.6e9);
    let exact = timoshenko_p_roots(&link, 3, FrequencyEquation::Full).unwrap();
    let e8 = rel(&exact, &fe_p(&link, 8, 3));
    let e16 = rel(&exact, &fe_p(&link, 16, 3));
    for j in 0..3 {
        let ratio = e8[j] / e16[j];
        assert!(
            (45.0..80.0).contains(&ratio),
            "mode {}: error ratio {ratio}",
            j + 1
        );
    }
}

/// No gaps and no spurious roots over 32 modes, through the second-spectrum cut-off: the j-th
/// analytic root matches the j-th FE eigenvalue (64 elements) to 1e-4, far closer than the
/// spacing of neighbouring modes, and some of the modes lie above the cut-off.
fn check_32_modes(g: f64) {
    let link = link_with_g(g);
    let exact = timoshenko_p_roots(&link, 32, FrequencyEquation::Full).unwrap();
    let fe = fe_p(&link, 64, 32);
    for (j, d) in rel(&exact, &fe).iter().enumerate() {
        assert!(
            d.abs() < 1e-4,
            "G = {g}, mode {}: FE differs by {d:e}",
            j + 1
        );
    }
    let cutoff_p = 1.0 / (link.r2() * link.b2()).sqrt();
    let above = exact.iter().filter(|&&p| p > cutoff_p).count();
    assert!(above >= 5, "G = {g}: only {above} modes above the cut-off");
    assert!(exact.windows(2).all(|w| w[1] > w[0] * (1.0 + 1e-6)));
}

#[test]
fn thirty_two_modes_without_gaps_g_2_6e9() {
    check_32_modes(2.6e9);
}

#[test]
fn thirty_two_modes_without_gaps_g_2_6e10() {
    check_32_modes(2.6e10);
}
