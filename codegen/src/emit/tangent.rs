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

use super::{Body, Emitter, Mode};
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

impl Emitter<'_> {
    /// One body that fills several matrices (`name`, rows, column count) from one plan and
    /// ends with `tail`. Accelerations `q̈` are read from the argument `qdd`.
    fn matrices_body(
        &mut self,
        matrices: &[(&str, &[Vec<ExprId>], TokenStream)],
        tail: syn::Expr,
    ) -> Vec<Stmt> {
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
        for ((name, _, cols), list) in matrices.iter().zip(&lists) {
            let assign = self.matrix_assign(name, list, &b);
            let v = format_ident!("{}", name);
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

    /// `Model::tangent`.
    pub(super) fn tangent_fn(&mut self) -> TokenStream {
        let (pp, pa) = (self.p_param(), self.p_arg());
        let j = &self.d.jacobians;
        let (dq, dqd) = (j.dq.clone(), j.dqd.clone());
        let body = self.matrices_body(
            &[("stiffness", &dq, quote!(N)), ("damping", &dqd, quote!(N))],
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
                ("value", &value, quote!(P)),
                ("rate", &rate, quote!(P)),
                ("accel", &accel, quote!(P)),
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
