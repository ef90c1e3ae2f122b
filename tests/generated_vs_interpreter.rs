//! The generated code and the generator's interpreter agree, for every model in `models/`, at
//! random points: the mass matrix, the right-hand side, the accelerations and the energies, to
//! 1e-12 relative (in the max norm of each quantity); and the generated Jacobians
//! (`Dynamics::tangent`, `Dynamics::prescribed_tangent`) agree with the interpreter's to
//! 1e-10 and with Ridders-extrapolated central differences of the generated `mass` and `rhs`
//! to 1e-8 relative.
//!
//! The two are independent evaluations of the same classified equations: the interpreter walks
//! the symbolic DAG with exact-rational coefficients rounded once; the generated code is the
//! emitted Rust, with hoisted constants and shared temporaries.

use std::collections::BTreeMap;

use flexdyn::runtime::basis::{Basis, LinkProperties, Normalisation, Theory};
use flexdyn::runtime::nalgebra::{SMatrix, SVector};
use flexdyn::runtime::{Dynamics, Prescribed};
use flexdyn_codegen::Derived;

const POINTS: usize = 25;
const TOL: f64 = 1e-12;
/// Generated against interpreted Jacobians: both exact, but an entry is a longer sum than a
/// piece of the right-hand side, so rounding differs more.
const JAC_TOL: f64 = 1e-10;
/// Generated Jacobians against difference quotients.
const FD_TOL: f64 = 1e-8;

/// A small deterministic generator (SplitMix64), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn derived(name: &str) -> Derived {
    let path = format!("{}/models/{name}.lag", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("model file");
    flexdyn_codegen::derive(&format!("models/{name}.lag"), &source, &Default::default())
        .unwrap_or_else(|f| panic!("{f}"))
}

/// Random values for everything the interpreter may ask for, except modal integrals.
fn random_point(d: &Derived, rng: &mut Rng) -> BTreeMap<String, f64> {
    let mut v = BTreeMap::new();
    for p in &d.params {
        // Physical parameters are positive; the link length must match the basis below.
        let value = if p.name == "L" {
            LinkProperties::table1().length
        } else {
            rng.range(0.5, 2.0)
        };
        v.insert(p.name.clone(), value);
    }
    for c in &d.coords {
        v.insert(c.name.clone(), rng.range(-1.0, 1.0));
        v.insert(format!("{}_dot", c.name), rng.range(-1.0, 1.0));
    }
    for p in &d.prescribed {
        v.insert(p.name.clone(), rng.range(-0.5, 0.5));
        v.insert(format!("{}_dot", p.name), rng.range(-1.0, 1.0));
        v.insert(format!("{}_ddot", p.name), rng.range(-1.0, 1.0));
    }
    // inputs are zero in a new generated model
    for i in &d.inputs {
        v.insert(i.name.clone(), 0.0);
    }
    v.insert("t".into(), rng.range(0.0, 1.0));
    v
}

#[path = "../codegen/tests/ridders/mod.rs"]
mod ridders;

/// The derivative of `f` at 0 by Ridders' method, with its error estimate.
fn ridders(f: &dyn Fn(f64) -> Vec<f64>, h0: f64) -> (Vec<f64>, f64) {
    ridders::ridders(|h| Some(f(h)), h0).expect("an infallible function")
}

/// `a` against the difference quotients `b` (column-major, as nalgebra stores them), to
/// [`FD_TOL`] of the larger max norm (floor 1e-9), widened only by the quotients' own
/// error (ten times Ridders' estimate, which is an order of magnitude: the 3-RPR residual at
/// these unphysically large modal coordinates is a difference of terms of order 1e4 whose
/// rounding, ~1e-12 / h, is the quotients' error, not the Jacobians').
fn close_fd(what: &str, model: &str, a: &[f64], b: &[f64], fd_err: f64) {
    let scale = a
        .iter()
        .chain(b)
        .fold(0.0_f64, |m, x| m.max(x.abs()))
        .max(1e-9);
    let err = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= FD_TOL * scale + 10.0 * fd_err,
        "{model}: {what} differs from the difference quotients by {err:e} (scale {scale:e}, quotient error {fd_err:e})\n generated {a:?}\n quotients {b:?}"
    );
}

fn close_vec(what: &str, model: &str, a: &[f64], b: &[f64]) {
    close_vec_tol(what, model, a, b, TOL)
}

fn close_vec_tol(what: &str, model: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let err = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= tol * scale.max(f64::MIN_POSITIVE),
        "{model}: {what} differs by {err:e} (scale {scale:e})\n generated   {a:?}\n interpreter {b:?}"
    );
}

macro_rules! compare {
    ($name:ident) => {{
        use flexdyn::models::$name as m;
        let name = stringify!($name);
        let d = derived(name);
        let mut rng = Rng(0x5EED ^ name.len() as u64);
        let mut solved = 0;
        // A closed chain needs consistent states, which random points are not: its generated
        // constraint pieces are compared with the interpreter in tests/slider_crank.rs.
        let constrained = !d.constraints.is_empty();
        for _ in 0..POINTS {
            if constrained {
                break;
            }
            let mut values = random_point(&d, &mut rng);
            let params = m::Params::from_lookup(|n| values.get(n).copied()).expect("all params");
            let integrals = if d.bases.is_empty() {
                m::Integrals::from_lookup(|_| None).expect("no integrals")
            } else {
                let modes = d
                    .integrals
                    .iter()
                    .flat_map(|i| i.factors.iter())
                    .map(|f| f.mode)
                    .max()
                    .unwrap_or(1) as usize;
                let theory = if d.bases.len() >= 2 {
                    Theory::Timoshenko
                } else {
                    Theory::EulerBernoulli
                };
                let basis = Basis::new(
                    &LinkProperties::table1(),
                    theory,
                    modes,
                    Normalisation::MaxPhi,
                )
                .expect("basis");
                m::Integrals::compute(&params, &basis).expect("integrals")
            };
            for n in m::Integrals::NAMES {
                values.insert(n.to_string(), integrals.get(n).expect("integral by name"));
            }
            let model = m::Model::new(params, integrals).expect("model");
            let q = SVector::<f64, { m::N }>::from_fn(|k, _| values[m::COORDINATES[k]]);
            let qd = SVector::<f64, { m::N }>::from_fn(|k, _| {
                values[&format!("{}_dot", m::COORDINATES[k])]
            });
            let p = Prescribed::<{ m::P }> {
                value: SVector::from_fn(|k, _| values[m::PRESCRIBED[k]]),
                rate: SVector::from_fn(|k, _| values[&format!("{}_dot", m::PRESCRIBED[k])]),
                accel: SVector::from_fn(|k, _| values[&format!("{}_ddot", m::PRESCRIBED[k])]),
            };
            let t = values["t"];
            let ev = flexdyn_codegen::evaluate(&d, &values).expect("interpreter");
            let mass: SMatrix<f64, { m::N }, { m::N }> = model.mass(t, &q, &p);
            close_vec("mass", name, mass.as_slice(), ev.mass.as_slice());
            let rhs = Dynamics::rhs(&model, t, &q, &qd, &p);
            close_vec("rhs", name, rhs.as_slice(), ev.rhs.as_slice());
            if let Ok(a) = Dynamics::accelerations(&model, t, &q, &qd, &p) {
                close_vec("accelerations", name, a.as_slice(), ev.qddot.as_slice());
                solved += 1;
            }
            let lookup = |a| {
                values
                    .get(&flexdyn_codegen::value_name(&d, a))
                    .copied()
                    .unwrap_or(f64::NAN)
            };
            jacobians_agree(name, &d, &values, &ev, &model, t, &q, &qd, &p);
            let (kin, pot) = Dynamics::energy(&model, t, &q, &qd, &p);
            close_vec(
                "energy",
                name,
                &[kin, pot],
                &[
                    d.ctx.eval(d.kinetic, &lookup),
                    d.ctx.eval(d.potential, &lookup),
                ],
            );
        }
        assert!(
            constrained || solved > POINTS / 2,
            "{name}: the mass matrix was singular at most random points"
        );
    }};
}

/// The generated tangents at `q̈` = the interpreter's accelerations, against the
/// interpreter's (`flexdyn eval --jacobian`) and against difference quotients of the
/// generated `R = M q̈ − rhs` (`q̈` held).
#[allow(clippy::too_many_arguments)]
fn jacobians_agree<M: Dynamics<N, P>, const N: usize, const P: usize>(
    name: &str,
    d: &Derived,
    values: &BTreeMap<String, f64>,
    ev: &flexdyn_codegen::Evaluation,
    model: &M,
    t: f64,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    p: &Prescribed<P>,
) {
    assert!(
        M::EXACT_TANGENT,
        "{name}: the generated tangent is not marked exact"
    );
    let qdd = SVector::<f64, N>::from_fn(|k, _| ev.qddot[k]);
    let tan = model.tangent(t, q, qd, &qdd, p);
    let pt = model.prescribed_tangent(t, q, qd, &qdd, p);
    let jac = flexdyn_codegen::evaluate_jacobian(d, values, ev).expect("interpreter Jacobian");
    close_vec_tol(
        "∂R/∂q",
        name,
        tan.stiffness.as_slice(),
        jac.dr_dq.as_slice(),
        JAC_TOL,
    );
    close_vec_tol(
        "∂R/∂q̇",
        name,
        tan.damping.as_slice(),
        jac.dr_dqdot.as_slice(),
        JAC_TOL,
    );
    let mine = [&pt.value, &pt.rate, &pt.accel];
    for (k, what) in ["∂R/∂p", "∂R/∂ṗ", "∂R/∂p̈"].into_iter().enumerate() {
        close_vec_tol(
            what,
            name,
            mine[k].as_slice(),
            jac.dr_dprescribed[k].as_slice(),
            JAC_TOL,
        );
    }
    let residual = |q: &SVector<f64, N>, qd: &SVector<f64, N>, p: &Prescribed<P>| {
        model.mass(t, q, p) * qdd - model.rhs(t, q, qd, p)
    };
    let step = |x: f64| 0.1 * x.abs().max(1.0);
    // Column by column: ∂R/∂q, ∂R/∂q̇.
    let mut fd_q = Vec::new();
    let mut fd_qd = Vec::new();
    let mut err: f64 = 0.0;
    for j in 0..N {
        let f = |h: f64| {
            let mut x = *q;
            x[j] += h;
            residual(&x, qd, p).as_slice().to_vec()
        };
        let (col, e) = ridders(&f, step(q[j]));
        fd_q.extend(col);
        err = err.max(e);
    }
    close_fd("∂R/∂q", name, tan.stiffness.as_slice(), &fd_q, err);
    err = 0.0;
    for j in 0..N {
        let f = |h: f64| {
            let mut x = *qd;
            x[j] += h;
            residual(q, &x, p).as_slice().to_vec()
        };
        let (col, e) = ridders(&f, step(qd[j]));
        fd_qd.extend(col);
        err = err.max(e);
    }
    close_fd("∂R/∂q̇", name, tan.damping.as_slice(), &fd_qd, err);
    for (k, what) in ["∂R/∂p", "∂R/∂ṗ", "∂R/∂p̈"].into_iter().enumerate() {
        let mut fd = Vec::new();
        err = 0.0;
        for j in 0..P {
            let slot = |pp: &mut Prescribed<P>, h: f64| match k {
                0 => pp.value[j] += h,
                1 => pp.rate[j] += h,
                _ => pp.accel[j] += h,
            };
            let x0 = [p.value[j], p.rate[j], p.accel[j]][k];
            let f = |h: f64| {
                let mut pp = *p;
                slot(&mut pp, h);
                residual(q, qd, &pp).as_slice().to_vec()
            };
            let (col, e) = ridders(&f, step(x0));
            fd.extend(col);
            err = err.max(e);
        }
        close_fd(what, name, mine[k].as_slice(), &fd, err);
    }
}

#[test]
fn generated_code_matches_the_interpreter_for_every_model() {
    flexdyn::for_each_model!(compare);
}
