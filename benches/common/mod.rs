//! Set-up shared by the benches: the default 3-RPR configuration, the model text at `r`
//! modes per link, a hand-written implementation of the paper's (3.17) written from the
//! paper (not from the generator), the values the interpreter needs, the modal-integral
//! table of a derivation, and a textual operation counter for generated source.
//!
//! Every bench checks, before timing anything, that the hand-written right-hand side agrees
//! with the generated one (r = 3) or with the interpreter (other r) to 1e-12.
#![allow(dead_code)]

pub mod yardstick;

use std::collections::BTreeMap;

use flexdyn::app::sim;
use flexdyn::app::{Config, ModelKind};
use flexdyn::models::compliant_3rpr;
use flexdyn_codegen::Atom;
use flexdyn_codegen::Derived;
use flexdyn_runtime::basis::Basis;
use flexdyn_runtime::nalgebra::{Cholesky, Const, SMatrix, SVector};
use flexdyn_runtime::quadrature::{Factor, modal_integral};
use flexdyn_runtime::trajectory::{Drive, DrivePrescription, Paper54};
use flexdyn_runtime::{Dynamics, DynamicsError, LinearParametric, Prescribed};

/// The shipped model, whose `const modes` the benches vary (a generator option, [`at`]).
pub const MODEL: &str = include_str!("../../models/compliant_3rpr.lag");

/// The generator options for the 3-RPR model at `r` modes per link.
pub fn at(r: usize) -> flexdyn_codegen::GenerateOptions {
    flexdyn_codegen::GenerateOptions::default().with_const("modes", r as i64)
}

/// Derives the 3-RPR model at `r` modes per link.
pub fn derive(r: usize) -> Derived {
    match flexdyn_codegen::derive("compliant_3rpr.lag", MODEL, &at(r)) {
        Ok(d) => d,
        Err(f) => panic!("derivation at r = {r} failed:\n{f}"),
    }
}

/// The default configuration of the Timoshenko model (Tables 1, 2; trajectory (5.4)).
pub fn config() -> Config {
    Config::defaults(ModelKind::TIMOSHENKO).expect("default configuration")
}

/// The Timoshenko basis with `r` modes for the default link.
pub fn basis(cfg: &Config, r: usize) -> Basis {
    sim::basis(cfg, ModelKind::TIMOSHENKO, r).expect("basis")
}

/// The default drive: trajectory (5.4) through the inverse kinematics.
pub fn drive(cfg: &Config) -> Drive<Paper54> {
    sim::drive(cfg).expect("drive")
}

/// The prescribed motion in the 3-RPR models' order: u_1..u_3, beta_1..beta_3, xp, yp, thp.
pub fn prescribed(drive: &Drive<Paper54>, t: f64) -> Prescribed<9> {
    let mut p = Prescribed::<9>::zero();
    if let Ok(s) = drive.at(t) {
        for i in 0..3 {
            let c = &s.chains[i];
            (p.value[i], p.rate[i], p.accel[i]) = (c.u, c.u_dot, c.u_ddot);
            (p.value[3 + i], p.rate[3 + i], p.accel[3 + i]) = (c.beta, c.beta_dot, c.beta_ddot);
        }
        let m = &s.platform;
        (p.value[6], p.rate[6], p.accel[6]) = (m.pose.x, m.rate.x, m.accel.x);
        (p.value[7], p.rate[7], p.accel[7]) = (m.pose.y, m.rate.y, m.accel.y);
        (p.value[8], p.rate[8], p.accel[8]) = (m.pose.theta, m.rate.theta, m.accel.theta);
    } else {
        let nan = SVector::<f64, 9>::from_element(f64::NAN);
        p = Prescribed {
            value: nan,
            rate: nan,
            accel: nan,
        };
    }
    p
}

/// The user path's prescription (the runtime's `DrivePrescription`, mapped by the model's
/// prescribed names) in the 3-RPR models' order: during a solve it computes only what the
/// model reads.
pub fn prescription(drive: &Drive<Paper54>) -> DrivePrescription<'_, Paper54, 9> {
    drive
        .prescription_named(&compliant_3rpr::PRESCRIBED)
        .expect("prescription")
}

/// The names of the prescribed slots [`prescribed`] fills.
pub const PRESCRIBED: [&str; 9] = [
    "u_1", "u_2", "u_3", "beta_1", "beta_2", "beta_3", "xp", "yp", "thp",
];

/// The generated r = 3 model at the default parameters.
pub fn generated(cfg: &Config) -> compliant_3rpr::Model {
    assert_eq!(
        compliant_3rpr::PRESCRIBED,
        PRESCRIBED,
        "prescribed order changed"
    );
    sim::build_model::<9, 9, compliant_3rpr::Model>(cfg, &BTreeMap::new())
        .expect("generated model")
        .0
}

/// A deterministic, non-trivial state of `n` coordinates: deflections ~1e-7 m, rates ~1e-3 m/s.
pub fn state<const N: usize>() -> (SVector<f64, N>, SVector<f64, N>) {
    let q = SVector::<f64, N>::from_fn(|k, _| 1e-7 * ((k as f64 + 1.0) * 0.7).sin());
    let qd = SVector::<f64, N>::from_fn(|k, _| 1e-3 * ((k as f64 + 1.0) * 1.3).cos());
    (q, qd)
}

/// A hand-written implementation of the paper's (3.17) for `R` modes per link
/// (`N = 3 R` coordinates, `delta_i_j` at `(i − 1) R + j − 1`), written from the paper with
/// the cross-mode terms, not from the generator:
///
/// ```text
/// Σ_k [ρ1 Q¹_jk + ρI q¹_jk] δ̈_ik + Σ_k [EI q²_jk + KAG (Q⁵_jk − M_jk − M_kj + q¹_jk)] δ_ik
///   − Σ_k ρ1 Q¹_jk β̇_i² δ_ik + (u_i Q²_j + Q³_j + L_f Q²_j) β̈_i + 2 u̇_i β̇_i Q²_j = 0
/// ```
///
/// with Q¹ = ∫φφ, Q² = ∫φ, Q³ = ∫xφ (times ρ1), q¹ = ∫ψψ, q² = ∫ψ'ψ', Q⁵ = ∫φ'φ',
/// M_jk = ∫φ'_j ψ_k over the link.
#[derive(Clone, Debug)]
pub struct Hand<const R: usize, const N: usize> {
    /// ρ1 Q¹_jk.
    q1: [[f64; R]; R],
    /// The constant stiffness block.
    k0: [[f64; R]; R],
    /// ρ1 Q²_j.
    q2: [f64; R],
    /// ρ1 (Q³_j + L_f Q²_j).
    q3: [f64; R],
    /// 2 ρ1 Q²_j.
    q2x2: [f64; R],
    mass: SMatrix<f64, N, N>,
    stiffness: SMatrix<f64, N, N>,
    chol: Cholesky<f64, Const<N>>,
}

impl<const R: usize, const N: usize> Hand<R, N> {
    /// Builds (3.17) from the parameters by name and a basis of at least `R` modes.
    pub fn new(params: &BTreeMap<&'static str, f64>, shapes: &Basis) -> Self {
        assert_eq!(N, 3 * R, "Hand<R, N> needs N = 3 R");
        let p = |n: &str| params[n];
        let (rho1, rho_i, ei, kag, l, lf) =
            (p("rho1"), p("rhoI"), p("EI"), p("KAG"), p("L"), p("Lf"));
        let int = |fs: &[(usize, usize, u8)], xp: u32| {
            let fs: Vec<Factor> = fs
                .iter()
                .map(|&(family, mode, deriv)| Factor {
                    family,
                    mode,
                    deriv,
                })
                .collect();
            modal_integral(shapes, &fs, xp, 0.0, l).expect("modal integral")
        };
        let (phi, psi) = (0, 1);
        let mut q1 = [[0.0; R]; R];
        let mut k0 = [[0.0; R]; R];
        let mut mb = [[0.0; R]; R];
        let (mut q2, mut q3, mut q2x2) = ([0.0; R], [0.0; R], [0.0; R]);
        for j in 0..R {
            let mj = j + 1;
            let qq2 = rho1 * int(&[(phi, mj, 0)], 0);
            q2[j] = qq2;
            q2x2[j] = 2.0 * qq2;
            q3[j] = rho1 * int(&[(phi, mj, 0)], 1) + lf * qq2;
            for k in 0..R {
                let mk = k + 1;
                let big_q1 = int(&[(phi, mj, 0), (phi, mk, 0)], 0);
                let small_q1 = int(&[(psi, mj, 0), (psi, mk, 0)], 0);
                let small_q2 = int(&[(psi, mj, 1), (psi, mk, 1)], 0);
                let big_q5 = int(&[(phi, mj, 1), (phi, mk, 1)], 0);
                let m_jk = int(&[(phi, mj, 1), (psi, mk, 0)], 0);
                let m_kj = int(&[(phi, mk, 1), (psi, mj, 0)], 0);
                q1[j][k] = rho1 * big_q1;
                mb[j][k] = rho1 * big_q1 + rho_i * small_q1;
                k0[j][k] = ei * small_q2 + kag * (big_q5 - m_jk - m_kj + small_q1);
            }
        }
        let mut mass = SMatrix::<f64, N, N>::zeros();
        let mut stiffness = SMatrix::<f64, N, N>::zeros();
        for i in 0..3 {
            for j in 0..R {
                for k in 0..R {
                    mass[(i * R + j, i * R + k)] = mb[j][k];
                    stiffness[(i * R + j, i * R + k)] = k0[j][k];
                }
            }
        }
        let chol = mass.cholesky().expect("mass positive definite");
        Self {
            q1,
            k0,
            q2,
            q3,
            q2x2,
            mass,
            stiffness,
            chol,
        }
    }

    /// `M δ̈ = rhs`: everything of (3.17) but the mass term, on the right.
    #[inline]
    pub fn rhs_of(&self, q: &SVector<f64, N>, p: &Prescribed<P9>) -> SVector<f64, N> {
        let mut v = SVector::<f64, N>::zeros();
        for i in 0..3 {
            let (u, ud) = (p.value[i], p.rate[i]);
            let (bd, bdd) = (p.rate[3 + i], p.accel[3 + i]);
            let b2 = bd * bd;
            let s = ud * bd;
            let o = i * R;
            for j in 0..R {
                let mut acc = -(u * self.q2[j] + self.q3[j]) * bdd - self.q2x2[j] * s;
                for k in 0..R {
                    acc += (self.q1[j][k] * b2 - self.k0[j][k]) * q[o + k];
                }
                v[o + j] = acc;
            }
        }
        v
    }
}

/// The number of prescribed coordinates of the 3-RPR models.
pub const P9: usize = 9;

impl<const R: usize, const N: usize> Dynamics<N, P9> for Hand<R, N> {
    const COORDINATES: [&'static str; N] = [""; N];
    const PRESCRIBED: [&'static str; P9] = PRESCRIBED;

    fn mass(&self, _t: f64, _q: &SVector<f64, N>, _p: &Prescribed<P9>) -> SMatrix<f64, N, N> {
        self.mass
    }

    fn rhs(
        &self,
        _t: f64,
        q: &SVector<f64, N>,
        _qd: &SVector<f64, N>,
        p: &Prescribed<P9>,
    ) -> SVector<f64, N> {
        self.rhs_of(q, p)
    }

    fn accelerations(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        _qd: &SVector<f64, N>,
        p: &Prescribed<P9>,
    ) -> Result<SVector<f64, N>, DynamicsError> {
        let a = self.chol.solve(&self.rhs_of(q, p));
        if a.iter().all(|x| x.is_finite()) {
            Ok(a)
        } else {
            Err(DynamicsError::SingularMass { t })
        }
    }

    /// Only the link's modal part: ½ q̇ᵀ M q̇ and ½ qᵀ K0 q (the solvers do not use it).
    fn energy(
        &self,
        _t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        _p: &Prescribed<P9>,
    ) -> (f64, f64) {
        (
            0.5 * qd.dot(&(self.mass * qd)),
            0.5 * q.dot(&(self.stiffness * q)),
        )
    }

    fn linear_parametric(
        &self,
    ) -> Result<&dyn LinearParametric<N, P9>, flexdyn_runtime::NotLinearParametric> {
        Ok(self)
    }
}

impl<const R: usize, const N: usize> LinearParametric<N, P9> for Hand<R, N> {
    fn mass_matrix(&self) -> SMatrix<f64, N, N> {
        self.mass
    }
    fn stiffness(&self) -> SMatrix<f64, N, N> {
        self.stiffness
    }
    fn parametric_stiffness(&self, _t: f64, p: &Prescribed<P9>) -> SMatrix<f64, N, N> {
        let mut k = SMatrix::<f64, N, N>::zeros();
        for i in 0..3 {
            let b2 = p.rate[3 + i] * p.rate[3 + i];
            for j in 0..R {
                for l in 0..R {
                    k[(i * R + j, i * R + l)] = -self.q1[j][l] * b2;
                }
            }
        }
        k
    }
    fn excitation(&self, _t: f64, p: &Prescribed<P9>) -> SVector<f64, N> {
        self.rhs_of(&SVector::zeros(), p)
    }
}

/// Converts the generator's integral factors to the runtime's.
fn factors(m: &flexdyn_codegen::ModalIntegral) -> Vec<Factor> {
    m.factors
        .iter()
        .map(|f| Factor {
            family: f.family as usize,
            mode: f.mode as usize,
            deriv: f.deriv as u8,
        })
        .collect()
}

/// Evaluates the whole modal-integral table of a derivation by quadrature: what
/// `Integrals::compute` does for a generated model, for any r.
pub fn integral_table(
    d: &Derived,
    params: &BTreeMap<&'static str, f64>,
    shapes: &Basis,
) -> Vec<f64> {
    let lookup = |a: Atom| {
        params
            .get(flexdyn_codegen::value_name(d, a).as_str())
            .copied()
            .unwrap_or(f64::NAN)
    };
    d.integrals
        .iter()
        .map(|m| {
            let (lo, hi) = (d.ctx.eval(m.lo, &lookup), d.ctx.eval(m.hi, &lookup));
            modal_integral(shapes, &factors(m), m.x_power, lo, hi).expect("modal integral")
        })
        .collect()
}

/// Every value the interpreter may need, by name: parameters, modal integrals, the state
/// `q`, `q̇`, the prescribed motion and `t`.
pub fn interp_values<const N: usize>(
    d: &Derived,
    params: &BTreeMap<&'static str, f64>,
    table: &[f64],
    t: f64,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    p: &Prescribed<9>,
) -> BTreeMap<String, f64> {
    let mut v: BTreeMap<String, f64> = params.iter().map(|(k, x)| (k.to_string(), *x)).collect();
    for (m, x) in d.integrals.iter().zip(table) {
        v.insert(m.name.clone(), *x);
    }
    assert_eq!(d.coords.len(), N, "coordinate count");
    for (k, c) in d.coords.iter().enumerate() {
        v.insert(c.name.clone(), q[k]);
        v.insert(format!("{}_dot", c.name), qd[k]);
    }
    for (k, name) in PRESCRIBED.iter().enumerate() {
        v.insert(name.to_string(), p.value[k]);
        v.insert(format!("{name}_dot"), p.rate[k]);
        v.insert(format!("{name}_ddot"), p.accel[k]);
    }
    v.insert("t".into(), t);
    v
}

/// max |a − b| / max |b|: the relative difference of two vectors.
pub fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "lengths differ");
    let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    diff / scale
}

/// Checks the hand-written (3.17) at `R` modes against the interpreter on the derived
/// equations at `R` modes, and returns the relative difference of the right-hand sides.
pub fn check_hand_against_interp<const R: usize, const N: usize>(
    cfg: &Config,
    hand: &Hand<R, N>,
    d: &Derived,
    shapes: &Basis,
) -> f64 {
    let params = cfg.model_params().expect("model parameters");
    let table = integral_table(d, &params, shapes);
    let t = 4e-4;
    let p = prescribed(&drive(cfg), t);
    let (q, qd) = state::<N>();
    let values = interp_values(d, &params, &table, t, &q, &qd, &p);
    let ev = flexdyn_codegen::evaluate(d, &values).expect("interpreter");
    let h = hand.rhs_of(&q, &p);
    let diff = rel_diff(h.as_slice(), ev.rhs.as_slice());
    assert!(
        diff < 1e-12,
        "hand-written (3.17) at r = {R} differs from the interpreter by {diff:e}"
    );
    diff
}

/// Operation counts of one generated function, read from its formatted source.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ops {
    /// Source lines of the function.
    pub lines: usize,
    /// Binary `+` and `−`.
    pub add: usize,
    /// `*` (and `/`).
    pub mul: usize,
    /// `.powi(` calls.
    pub powi: usize,
    /// Other calls (`name(`), constructors and methods included.
    pub calls: usize,
}

/// Counts operations per function (`fn name(` … the next `fn`) in formatted generated
/// source. A textual yardstick: prettyplease puts spaces around binary operators, so
/// ` + `, ` - `, ` * `, ` / ` are binary and `-x` is unary (not counted).
pub fn count_ops(src: &str) -> Vec<(String, Ops)> {
    let mut out: Vec<(String, Ops)> = Vec::new();
    for line in src.lines() {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed
            .strip_prefix("pub fn ")
            .or_else(|| trimmed.strip_prefix("fn "))
        {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            out.push((name, Ops::default()));
        }
        let Some((_, ops)) = out.last_mut() else {
            continue;
        };
        if trimmed.starts_with("///") || trimmed.starts_with("//") {
            continue;
        }
        ops.lines += 1;
        let padded = format!(" {trimmed}");
        ops.add += padded.matches(" + ").count() + padded.matches(" - ").count();
        ops.mul += padded.matches(" * ").count() + padded.matches(" / ").count();
        ops.powi += padded.matches(".powi(").count();
        let b = padded.as_bytes();
        for (k, _) in padded.match_indices('(') {
            if k > 0 && (b[k - 1].is_ascii_alphanumeric() || b[k - 1] == b'_' || b[k - 1] == b'>') {
                ops.calls += 1;
            }
        }
        ops.calls -= padded.matches(".powi(").count();
        if trimmed.starts_with("pub fn ") || trimmed.starts_with("fn ") {
            ops.calls = ops.calls.saturating_sub(1);
        }
    }
    out
}
