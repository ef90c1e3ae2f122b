//! Emission of the symbolic Jacobians ([`crate::jacobian`]): `Model::tangent` (the mass, the
//! tangent stiffness `∂R/∂q` with `∂(M q̈)/∂q`, the tangent damping `∂R/∂q̇`) and
//! `Model::prescribed_tangent` (`∂R/∂p`, `∂R/∂ṗ`, `∂R/∂p̈`), which override the runtime's
//! finite-difference defaults of `Dynamics::tangent` and `Dynamics::prescribed_tangent`.
//!
//! Each function is one body planned over all of its matrices, so a subexpression shared by
//! two of them (a `sin β̇`, a product of parameters) is computed once; structurally zero
//! entries are not assigned, so the matrices are filled only on their non-zero pattern (for
//! the 3-RPR models, `r × r` blocks per chain).

use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use syn::{Stmt, parse_quote};

use super::{Body, Emitter, Mode, ast};
use crate::sym::ExprId;

/// The `(row, column, entry)` list of a matrix given by rows, zeros included (they are
/// skipped when assigned).
fn entries(rows: &[Vec<ExprId>]) -> Vec<(usize, usize, ExprId)> {
    let mut v = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        for (j, &id) in row.iter().enumerate() {
            v.push((i, j, id));
        }
    }
    v
}

/// One matrix a tangent body fills: its local's name, its entries by rows, its column count,
/// and its start value (`None`: zeros).
type Filled<'a> = (&'a str, &'a [Vec<ExprId>], TokenStream, Option<syn::Expr>);

impl Emitter<'_> {
    /// One body that fills several matrices (`name`, rows, column count) from one plan and
    /// ends with `tail`. Accelerations `q̈` are read from the argument `qdd`.
    /// A matrix given with a start value (`Some(init)`) is `init` plus its entries, which are
    /// added (`+=`); one without starts from zeros.
    fn matrices_body(&mut self, matrices: &[Filled<'_>], tail: syn::Expr) -> Vec<Stmt> {
        let lists: Vec<Vec<(usize, usize, ExprId)>> =
            matrices.iter().map(|m| entries(m.1)).collect();
        let roots: Vec<ExprId> = lists.iter().flatten().map(|e| e.2).collect();
        self.qdd_argument = true;
        let plan = self.plan(&roots, Mode::Method);
        let b = Body {
            plan: &plan,
            mode: Mode::Method,
        };
        let mut body = self.temps(&b);
        for ((name, _, cols, init), list) in matrices.iter().zip(&lists) {
            let v = format_ident!("{}", name);
            if let Some(init) = init {
                let mut adds = Vec::new();
                for &(i, j, id) in list {
                    if !self.is_zero(id) {
                        let place = ast::index2(ast::var(name), i, j);
                        let (t, _) = self.expr(id, &b);
                        adds.push(parse_quote!(#place += #t;));
                    }
                }
                if adds.is_empty() {
                    body.push(parse_quote!(let #v = #init;));
                } else {
                    body.push(parse_quote!(let mut #v = #init;));
                    body.extend(adds);
                }
                continue;
            }
            let assign = self.matrix_assign(name, list, &b);
            if assign.is_empty() {
                body.push(parse_quote!(let #v = SMatrix::<f64, N, #cols>::zeros();));
            } else {
                body.push(parse_quote!(let mut #v = SMatrix::<f64, N, #cols>::zeros();));
                body.extend(assign);
            }
        }
        self.qdd_argument = false;
        body.push(Stmt::Expr(tail, None));
        body
    }

    /// The tangent stiffness `∂R/∂q` to emit: its entries, or — when `K0` or `K(t)` has
    /// constant blocks ([`super::blocks`], the models with many modes) — the start value
    /// `self.stiffness + self.parametric_stiffness(t, p)` and the entries of
    /// `∂R/∂q − K0 − K(t)` (exact: the difference of the hash-consed sums, expanded when it
    /// does not cancel at once; zero for a constant mass). Written entry by entry, the 3-RPR
    /// tangent at 32 modes was ≈ 9 000 scalar statements that repeated `K0` and `K(t)` and
    /// took rustc most of the module's compile time; the blocks are already computed once
    /// in `Model::new`. Small models keep one statement per entry, which names the integrals.
    fn tangent_stiffness(&mut self) -> (Vec<Vec<ExprId>>, Option<syn::Expr>) {
        let dq = self.d.jacobians.dq.clone();
        let k0 = self.k0_entries();
        let blocked =
            !self.kt_split().blocks.is_empty() || !self.constant_split(&k0).blocks.is_empty();
        if !blocked {
            return (dq, None);
        }
        let mut rest = dq;
        for (i, row) in rest.iter_mut().enumerate() {
            let e = &self.d.equations[i];
            for (j, entry) in row.iter_mut().enumerate() {
                let known = self.ctx.add(vec![e.k0[j], e.kt[j]]);
                let diff = self.ctx.sub(*entry, known);
                *entry = if self.ctx.is_zero(diff) {
                    diff
                } else {
                    self.ctx.expand(diff).unwrap_or(diff)
                };
            }
        }
        let pa = self.p_arg();
        let init: syn::Expr = parse_quote!(self.stiffness + self.parametric_stiffness(t #pa));
        (rest, Some(init))
    }

    /// `Model::tangent`.
    pub(super) fn tangent_fn(&mut self) -> TokenStream {
        let (pp, pa) = (self.p_param(), self.p_arg());
        let (dq, stiffness_init) = self.tangent_stiffness();
        let dqd = self.d.jacobians.dqd.clone();
        let body = self.matrices_body(
            &[
                ("stiffness", &dq, quote!(N), stiffness_init),
                ("damping", &dqd, quote!(N), None),
            ],
            parse_quote!(flexdyn_runtime::ode::TangentMatrices {
                mass: self.mass_matrix(t, q #pa),
                stiffness,
                damping,
            }),
        );
        let body = self.body(body);
        quote! {
            /// The tangent matrices of the residual `R = M q̈ − rhs` at one point, from the
            /// symbolic derivatives of the equations: `M`, the tangent stiffness `∂R/∂q`
            /// (with `∂(M q̈)/∂q`, which reads `qdd`, when the mass depends on `q`) and the
            /// tangent damping `∂R/∂q̇`. Only structurally non-zero entries are computed.
            #[allow(unused_variables)]
            pub fn tangent(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>, qdd: &SVector<f64, N> #pp) -> flexdyn_runtime::ode::TangentMatrices<N> {
                #body
            }
        }
    }

    /// `Model::prescribed_tangent`.
    pub(super) fn prescribed_tangent_fn(&mut self) -> TokenStream {
        let pp = self.p_param();
        let j = &self.d.jacobians;
        let (value, rate, accel) = (j.value.clone(), j.rate.clone(), j.accel.clone());
        let body = self.matrices_body(
            &[
                ("value", &value, quote!(P), None),
                ("rate", &rate, quote!(P), None),
                ("accel", &accel, quote!(P), None),
            ],
            parse_quote!(flexdyn_runtime::ode::PrescribedTangent { value, rate, accel }),
        );
        let body = self.body(body);
        quote! {
            /// The derivatives of the residual `R = M q̈ − rhs` with respect to each
            /// prescribed value, rate and acceleration (columns in `PRESCRIBED` order), from
            /// the symbolic derivatives of the equations; `qdd` is read where the mass
            /// depends on a prescribed value.
            #[allow(unused_variables)]
            pub fn prescribed_tangent(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>, qdd: &SVector<f64, N> #pp) -> flexdyn_runtime::ode::PrescribedTangent<N, P> {
                #body
            }
        }
    }
}

/// The `Dynamics` methods that hand the trait's tangents to the inherent ones (`pt`, `pa`:
/// the trait's `p` parameter and the inherent call's `p` argument, see `Emitter::p_trait`).
pub(super) fn dynamics_methods(pt: &TokenStream, pa: &TokenStream) -> TokenStream {
    quote! {
        const EXACT_TANGENT: bool = true;
        fn tangent(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>, qdd: &SVector<f64, N>, #pt) -> flexdyn_runtime::ode::TangentMatrices<N> {
            Model::tangent(self, t, q, qd, qdd #pa)
        }
        fn prescribed_tangent(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>, qdd: &SVector<f64, N>, #pt) -> flexdyn_runtime::ode::PrescribedTangent<N, P> {
            Model::prescribed_tangent(self, t, q, qd, qdd #pa)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// From 8 modes (constant blocks) the 3-RPR tangent stiffness is `K0 + K(t)` exactly:
    /// the difference of every entry cancels symbolically, so `tangent` writes nothing but
    /// the start value; below, every entry is written as before.
    #[test]
    fn tangent_stiffness_is_the_blocks_plus_an_exact_rest() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/compliant_3rpr.lag");
        let text = std::fs::read_to_string(path).expect("the 3-RPR model is shipped");
        for r in [3, 8] {
            let opts = crate::GenerateOptions::default().with_const("modes", r);
            let d = crate::derive(path, &text, &opts).unwrap_or_else(|f| panic!("{f}"));
            let mut e = Emitter::new(&d);
            let (rest, init) = e.tangent_stiffness();
            if r < super::super::blocks::MIN_BLOCK as i64 {
                assert!(init.is_none(), "r = {r}");
                assert_eq!(rest, d.jacobians.dq, "r = {r}");
            } else {
                assert!(init.is_some(), "r = {r}");
                let nonzero = rest
                    .iter()
                    .flatten()
                    .filter(|&&id| !e.ctx.is_zero(id))
                    .count();
                assert_eq!(
                    nonzero, 0,
                    "r = {r}: ∂R/∂q − K0 − K(t) has non-zero entries"
                );
                let dq_nonzero = d
                    .jacobians
                    .dq
                    .iter()
                    .flatten()
                    .filter(|&&id| !e.ctx.is_zero(id))
                    .count();
                assert!(
                    dq_nonzero >= 3 * (r * r) as usize,
                    "r = {r}: the blocks are there"
                );
            }
        }
    }
}
