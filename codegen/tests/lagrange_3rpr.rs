//! The compliant 3-RPR stage: every equation of δ_ij is the paper's (3.17) term by term
//! (with the cross-mode terms Σ_k that the paper's diagonal form leaves out, docs/errata.md §3.17),
//! the Euler–Bernoulli model is (3.20), and the complete rotary-inertia variant adds exactly
//! ρI β̈_i ∫ψ_j (docs/errata.md §3.7 item 5). Expected expressions are built from text and compared
//! canonically (identical `ExprId`s).

mod sym_support;

use flexdyn_codegen::Derived;
use sym_support::expr;

fn model(name: &str) -> String {
    let path = format!("{}/../models/{name}.lag", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The shipped model `name` derived with `const modes` set to `modes` (a generator option,
/// not an edit of the text).
fn with_modes(name: &str, modes: usize) -> Derived {
    let opts = flexdyn_codegen::GenerateOptions::default().with_const("modes", modes as i64);
    flexdyn_codegen::derive(&format!("models/{name}.lag"), &model(name), &opts)
        .unwrap_or_else(|f| panic!("{f}"))
}

fn pair(a: usize, b: usize) -> (usize, usize) {
    (a.min(b), a.max(b))
}

/// The rigid-body-coupling and Coriolis terms of (3.17), common to every variant.
fn common(i: usize, j: usize) -> Vec<String> {
    vec![
        format!("2*rho1*i_phi_{j}*der(u_{i})*der(beta_{i})"),
        format!("rho1*i_phi_{j}*u_{i}*der(beta_{i},2)"),
        format!("rho1*i_phi_{j}_x1*der(beta_{i},2)"),
        format!("Lf*rho1*i_phi_{j}*der(beta_{i},2)"),
    ]
}

/// (3.17) for δ_ij with `modes` modes, the Σ_k cross-mode terms included.
fn timoshenko(i: usize, j: usize, modes: usize) -> String {
    let mut t = common(i, j);
    for k in 1..=modes {
        let (a, b) = pair(j, k);
        t.push(format!("rho1*i_phi_{a}_phi_{b}*der(delta_{i}_{k},2)"));
        t.push(format!("rhoI*i_psi_{a}_psi_{b}*der(delta_{i}_{k},2)"));
        t.push(format!(
            "-rho1*i_phi_{a}_phi_{b}*delta_{i}_{k}*der(beta_{i})^2"
        ));
        t.push(format!("EI*i_dpsi_{a}_dpsi_{b}*delta_{i}_{k}"));
        // ½ KAG (−2 (M_jk + M_kj) + 2 Q5_jk + 2 q1_jk) δ_k, M symmetrised
        t.push(format!(
            "1/2*KAG*(-2*(i_dphi_{j}_psi_{k} + i_dphi_{k}_psi_{j}) + 2*i_dphi_{a}_dphi_{b} + 2*i_psi_{a}_psi_{b})*delta_{i}_{k}"
        ));
    }
    t.join(" + ")
}

/// (3.20) for δ_ij: no shear, no rotary inertia, q² = ∫φ''_j φ''_k.
fn euler_bernoulli(i: usize, j: usize, modes: usize) -> String {
    let mut t = common(i, j);
    for k in 1..=modes {
        let (a, b) = pair(j, k);
        t.push(format!("rho1*i_phi_{a}_phi_{b}*der(delta_{i}_{k},2)"));
        t.push(format!(
            "-rho1*i_phi_{a}_phi_{b}*delta_{i}_{k}*der(beta_{i})^2"
        ));
        t.push(format!("EI*i_d2phi_{a}_d2phi_{b}*delta_{i}_{k}"));
    }
    t.join(" + ")
}

fn check_all(d: &mut Derived, modes: usize, expected: impl Fn(usize, usize, usize) -> String) {
    assert_eq!(d.coords.len(), 3 * modes);
    for i in 1..=3 {
        for j in 1..=modes {
            let k = (i - 1) * modes + (j - 1);
            assert_eq!(d.coords[k].name, format!("delta_{i}_{j}"));
            let e = expr(&mut d.ctx, &expected(i, j, modes));
            let e = d.ctx.expand(e).expect("expand");
            let got = d.equations[k].residual;
            assert_eq!(
                got,
                e,
                "equation of delta_{i}_{j}:\n got      {}\n expected {}",
                d.ctx.text(got),
                d.ctx.text(e)
            );
        }
    }
}

#[test]
fn timoshenko_equations_are_3_17() {
    for modes in [1, 2, 3] {
        let mut d = with_modes("compliant_3rpr", modes);
        check_all(&mut d, modes, timoshenko);
    }
}

#[test]
fn euler_bernoulli_equations_are_3_20() {
    for modes in [1, 3] {
        let mut d = with_modes("compliant_3rpr_eb", modes);
        check_all(&mut d, modes, euler_bernoulli);
    }
}

#[test]
fn full_rotary_inertia_adds_rho_i_psi_beta_ddot() {
    let modes = 2;
    let mut d = with_modes("compliant_3rpr_full", modes);
    check_all(&mut d, modes, |i, j, m| {
        format!("{} + rhoI*i_psi_{j}*der(beta_{i},2)", timoshenko(i, j, m))
    });
}

#[test]
fn timoshenko_classification_is_3_19() {
    let modes = 2;
    let mut d = with_modes("compliant_3rpr", modes);
    assert!(d.mass_constant, "{}", d.form_reason);
    assert!(d.linear_parametric, "{}", d.form_reason);
    let n = d.coords.len();
    let np = d.prescribed.len();
    // prescribed order: u_1..u_3, beta_1..beta_3, xp, yp, thp
    assert_eq!(np, 9);
    let (i, j) = (2, 1);
    let row = (i - 1) * modes + (j - 1);
    let eq = d.equations[row].clone();
    for col in 0..n {
        let (ci, ck) = (col / modes + 1, col % modes + 1);
        let (a, b) = pair(j, ck);
        let (m, k0, kt) = if ci == i {
            (
                format!("rho1*i_phi_{a}_phi_{b} + rhoI*i_psi_{a}_psi_{b}"),
                format!(
                    "EI*i_dpsi_{a}_dpsi_{b} + KAG*(i_dphi_{a}_dphi_{b} - i_dphi_{j}_psi_{ck} - i_dphi_{ck}_psi_{j} + i_psi_{a}_psi_{b})"
                ),
                format!("-rho1*i_phi_{a}_phi_{b}*der(beta_{i})^2"),
            )
        } else {
            ("0".into(), "0".into(), "0".into())
        };
        for (got, want, what) in [
            (eq.mass[col], m, "M"),
            (eq.k0[col], k0, "K0"),
            (eq.kt[col], kt, "K(t)"),
        ] {
            let w = expr(&mut d.ctx, &want);
            let w = d.ctx.expand(w).expect("expand");
            assert_eq!(got, w, "{what}[{row}][{col}]: got {}", d.ctx.text(got));
        }
    }
    for m in 0..np {
        let want = if m == 3 + (i - 1) {
            format!("rho1*(u_{i}*i_phi_{j} + Lf*i_phi_{j} + i_phi_{j}_x1)")
        } else {
            "0".into()
        };
        let w = expr(&mut d.ctx, &want);
        let w = d.ctx.expand(w).expect("expand");
        assert_eq!(
            eq.coupling[m],
            w,
            "N[{m}]: got {}",
            d.ctx.text(eq.coupling[m])
        );
    }
    let w = expr(
        &mut d.ctx,
        &format!("2*rho1*i_phi_{j}*der(u_{i})*der(beta_{i})"),
    );
    assert_eq!(eq.coriolis, w, "C: got {}", d.ctx.text(eq.coriolis));
    assert!(
        d.ctx.is_zero(eq.forcing),
        "F: got {}",
        d.ctx.text(eq.forcing)
    );
}

#[test]
fn modal_integral_table_is_deduplicated_and_sorted_factors() {
    let d = with_modes("compliant_3rpr", 3);
    let mut names: Vec<&str> = d.integrals.iter().map(|m| m.name.as_str()).collect();
    let n = names.len();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), n, "duplicate names");
    for m in &d.integrals {
        let mut f = m.factors.clone();
        f.sort();
        assert_eq!(f, m.factors);
    }
    // ∫φ_jφ_k (6) ∫ψψ (6) ∫ψ'ψ' (6) ∫φ'φ' (6) ∫φ'_jψ_k (9) ∫φ_j (3) ∫xφ_j (3) = 39
    assert_eq!(d.integrals.len(), 39, "{names:?}");
    let phi12 = d
        .integrals
        .iter()
        .find(|m| m.name == "i_phi_1_phi_2")
        .expect("i_phi_1_phi_2");
    assert_eq!(phi12.text, "∫_0^L phi_1 phi_2 dx");
    let x = d
        .integrals
        .iter()
        .find(|m| m.name == "i_phi_2_x1")
        .expect("i_phi_2_x1");
    assert_eq!(x.x_power, 1);
    assert_eq!(x.text, "∫_0^L phi_2 x dx");
}
