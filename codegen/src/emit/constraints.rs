//! The Rust of a closed chain's constraints and of run-time inputs, beside the other pieces:
//! `C` and `CONSTRAINTS`, `Model::constraint_residual` (φ), `constraint_jacobian` (G),
//! `constraint_velocity_rhs` (ν) and `constraint_gamma` (γ), the runtime's
//! `constrained::Constraints` trait; `NI`, `INPUTS` and the `Model::inputs` slot the forces
//! read (set by the caller before an evaluation — the place the FMU and C layers can write
//! to). Models with neither get nothing from here, so their output is unchanged.

use proc_macro2::TokenStream;
use quote::quote;

use super::{Body, Emitter, Mode, ast, doc, fill};
use crate::sym::ExprId;

impl Emitter<'_> {
    /// The field of `Model` that holds the inputs, and its initial value in `Model::new`.
    pub(super) fn input_field(&self) -> (TokenStream, TokenStream) {
        if self.d.inputs.is_empty() {
            return (TokenStream::new(), TokenStream::new());
        }
        (
            quote! {
                /// The run-time inputs, in the order of `INPUTS` (zero after `Model::new`);
                /// the forces read them at every evaluation.
                pub inputs: [f64; NI],
            },
            quote!(inputs: [0.0; NI],),
        )
    }

    /// The items of constraints and inputs (after `impl Model`): constants, the constraint
    /// methods and the runtime's trait.
    pub(super) fn constraint_items(&mut self) -> TokenStream {
        let d = self.d;
        let mut out = TokenStream::new();
        if !d.inputs.is_empty() {
            let ni_lit = proc_macro2::Literal::usize_unsuffixed(d.inputs.len());
            let names = d.inputs.iter().map(|e| e.name.as_str());
            out.extend(quote! {
                /// Number of run-time inputs.
                pub const NI: usize = #ni_lit;
                /// Names of the inputs, in the order of `Model::inputs`.
                pub const INPUTS: [&str; NI] = [#(#names),*];
            });
        }
        if d.constraints.is_empty() {
            return out;
        }
        let c_lit = proc_macro2::Literal::usize_unsuffixed(d.constraints.len());
        let names = d.constraints.iter().map(|e| e.entry.name.as_str());
        let (pp, pa, pt) = (self.p_param(), self.p_arg(), self.p_trait());
        let args_q = quote!(t: f64, q: &SVector<f64, N> #pp);
        let trait_q = quote!(t: f64, q: &SVector<f64, N>, #pt);
        let phi: Vec<ExprId> = d.constraints.iter().map(|c| c.phi).collect();
        let nu: Vec<ExprId> = d.constraints.iter().map(|c| c.velocity_rhs).collect();
        let gamma: Vec<ExprId> = d.constraints.iter().map(|c| c.gamma).collect();
        let phi_body = self.constraint_vector(&phi);
        let nu_body = self.constraint_vector(&nu);
        let gamma_body = self.constraint_vector(&gamma);
        let mut entries = Vec::new();
        for (i, con) in d.constraints.iter().enumerate() {
            for (j, &g) in con.jacobian.iter().enumerate() {
                entries.push((i, j, g));
            }
        }
        let plan = self.plan(
            &entries.iter().map(|e| e.2).collect::<Vec<_>>(),
            Mode::Method,
        );
        let b = Body {
            plan: &plan,
            mode: Mode::Method,
        };
        let temps = self.temps(&b);
        let assign = self.matrix_assign("g", &entries, &b);
        let g_body = self.body(fill(temps, "g", quote!(SMatrix::<f64, C, N>), assign));
        let doc_phi = doc(
            "The constraints φ(q, p, t), zero on the constraint manifold, in the order of `CONSTRAINTS`.",
        );
        let doc_g = doc("The constraint Jacobian `G = ∂φ/∂q`.");
        let doc_nu = doc(
            "ν with `G q̇ = ν`: the velocity constraint's right-hand side (−∂φ/∂t along the prescribed motion).",
        );
        let doc_gamma = doc(
            "γ with `G q̈ = γ`: the acceleration constraint's right-hand side, `−(Ġ q̇ + 2 ∂²φ/∂q∂t q̇ + ∂²φ/∂t²)`.",
        );
        out.extend(quote! {
            /// Number of holonomic constraints.
            pub const C: usize = #c_lit;
            /// Names of the constraints, in the order of φ and of the multipliers λ.
            pub const CONSTRAINTS: [&str; C] = [#(#names),*];

            impl Model {
                #doc_phi
                #[allow(unused_variables)]
                pub fn constraint_residual(&self, #args_q) -> SVector<f64, C> {
                    #phi_body
                }
                #doc_g
                #[allow(unused_variables)]
                pub fn constraint_jacobian(&self, #args_q) -> SMatrix<f64, C, N> {
                    #g_body
                }
                #doc_nu
                #[allow(unused_variables)]
                pub fn constraint_velocity_rhs(&self, #args_q) -> SVector<f64, C> {
                    #nu_body
                }
                #doc_gamma
                #[allow(unused_variables)]
                pub fn constraint_gamma(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N> #pp) -> SVector<f64, C> {
                    #gamma_body
                }
            }

            impl flexdyn_runtime::constrained::Constraints<N, P, C> for Model {
                const CONSTRAINTS: [&'static str; C] = CONSTRAINTS;
                fn constraint_residual(&self, #trait_q) -> SVector<f64, C> {
                    Model::constraint_residual(self, t, q #pa)
                }
                fn constraint_jacobian(&self, #trait_q) -> SMatrix<f64, C, N> {
                    Model::constraint_jacobian(self, t, q #pa)
                }
                fn constraint_velocity_rhs(&self, #trait_q) -> SVector<f64, C> {
                    Model::constraint_velocity_rhs(self, t, q #pa)
                }
                fn constraint_gamma(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>, #pt) -> SVector<f64, C> {
                    Model::constraint_gamma(self, t, q, qd #pa)
                }
            }
        });
        out
    }

    /// The body of a method returning one value per constraint.
    fn constraint_vector(&mut self, roots: &[ExprId]) -> TokenStream {
        let plan = self.plan(roots, Mode::Method);
        let b = Body {
            plan: &plan,
            mode: Mode::Method,
        };
        let temps = self.temps(&b);
        let mut assign = Vec::new();
        for (i, &id) in roots.iter().enumerate() {
            if self.is_zero(id) {
                continue;
            }
            let (e, _) = self.expr(id, &b);
            assign.push(ast::assign_stmt(
                ast::index(ast::var("v"), ast::usize_lit(i)),
                e,
            ));
        }
        self.body(fill(temps, "v", quote!(SVector::<f64, C>), assign))
    }
}
