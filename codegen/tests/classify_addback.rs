//! The classification invariant, proven symbolically for every model in `models/`:
//! residual ≡ Σ M q̈ + Σ (K0 + K(t)) q + Σ N p̈ + C − F, with identical canonical forms,
//! and each piece obeys its class (K0 constant, K(t) free of q and q̇, …).

mod sym_support;

use flexdyn_codegen::Derived;
use flexdyn_codegen::{Atom, ExprId};
use sym_support::derive_src;

fn models() -> Vec<(String, String)> {
    let dir = format!("{}/../models", env!("CARGO_MANIFEST_DIR"));
    let mut out: Vec<(String, String)> = std::fs::read_dir(&dir)
        .expect("models dir")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "lag"))
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read_to_string(&p).expect("read"),
            )
        })
        .collect();
    out.sort();
    out
}

fn add_back(d: &mut Derived, k: usize) -> ExprId {
    let eq = d.equations[k].clone();
    let c = &mut d.ctx;
    let mut terms = Vec::new();
    for j in 0..eq.mass.len() {
        let qdd = c.atom(Atom::Coord {
            index: j as u32,
            order: 2,
        });
        let q = c.atom(Atom::Coord {
            index: j as u32,
            order: 0,
        });
        terms.push(c.mul2(eq.mass[j], qdd));
        let s = c.add2(eq.k0[j], eq.kt[j]);
        terms.push(c.mul2(s, q));
    }
    for m in 0..eq.coupling.len() {
        let pdd = c.atom(Atom::Prescribed {
            index: m as u32,
            order: 2,
        });
        terms.push(c.mul2(eq.coupling[m], pdd));
    }
    terms.push(eq.coriolis);
    terms.push(c.neg(eq.forcing));
    let sum = c.add(terms);
    c.expand(sum).expect("expand")
}

#[test]
fn pieces_add_back_to_the_residual_for_every_model() {
    let all = models();
    assert!(
        all.len() >= 4,
        "expected the models folder to hold the models"
    );
    for (path, src) in all {
        let mut d = derive_src(&src);
        assert_eq!(d.equations.len(), d.coords.len(), "{path}");
        for k in 0..d.equations.len() {
            let back = add_back(&mut d, k);
            let r = d.equations[k].residual;
            assert_eq!(
                back,
                r,
                "{path} equation {k}: {} vs {}",
                d.ctx.text(back),
                d.ctx.text(r)
            );
            let eq = d.equations[k].clone();
            for j in 0..eq.k0.len() {
                let k0_bad = d.ctx.depends_on_any(eq.k0[j], |a| {
                    matches!(a, Atom::Coord { .. } | Atom::Prescribed { .. } | Atom::Time)
                });
                assert!(!k0_bad, "{path}: K0 not constant: {}", d.ctx.text(eq.k0[j]));
                let kt_bad = d
                    .ctx
                    .depends_on_any(eq.kt[j], |a| matches!(a, Atom::Coord { .. }));
                assert!(
                    !kt_bad,
                    "{path}: K(t) depends on q: {}",
                    d.ctx.text(eq.kt[j])
                );
            }
            for m in eq
                .mass
                .iter()
                .chain(&eq.coupling)
                .chain([&eq.coriolis, &eq.forcing])
            {
                let acc = d.ctx.depends_on_any(*m, |a| {
                    matches!(
                        a,
                        Atom::Coord { order: 2.., .. } | Atom::Prescribed { order: 3.., .. }
                    )
                });
                assert!(
                    !acc,
                    "{path}: an acceleration left in a coefficient: {}",
                    d.ctx.text(*m)
                );
            }
        }
    }
}

/// Case: model → (mass constant, linear-parametric).
fn check_form(name: &str, mass_constant: bool, linear: bool) {
    let path = format!("{}/../models/{name}.lag", env!("CARGO_MANIFEST_DIR"));
    let d = derive_src(&std::fs::read_to_string(path).expect("read"));
    assert_eq!(
        (d.mass_constant, d.linear_parametric),
        (mass_constant, linear),
        "{name}: {}",
        d.form_reason
    );
    assert!(!d.form_reason.is_empty());
}

#[test]
fn model_forms() {
    check_form("spring_pendulum", false, false);
    check_form("cart_pendulum", false, false);
    // damping −c q̇ is a single velocity: F depends on q̇, so not the perturbation form
    check_form("driven_oscillator", true, false);
    check_form("compliant_3rpr", true, true);
    check_form("compliant_3rpr_eb", true, true);
    check_form("compliant_3rpr_full", true, true);
}

#[test]
fn driven_oscillator_force_and_stiffness() {
    let path = format!(
        "{}/../models/driven_oscillator.lag",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut d = derive_src(&std::fs::read_to_string(path).expect("read"));
    let eq = d.equations[0].clone();
    let want = sym_support::expr(&mut d.ctx, "k*z - c*der(q) + c*der(z)");
    assert_eq!(eq.forcing, want, "F = {}", d.ctx.text(eq.forcing));
    let k = sym_support::expr(&mut d.ctx, "k");
    assert_eq!(eq.k0[0], k);
    assert!(d.form_reason.contains("forcing"), "{}", d.form_reason);
}
