//! The `flexdyn_runtime::GeneratedModel` implementation of a generated module: the names,
//! units (as written and in SI base units) and docs of its quantities, and the forwarding of
//! `Params`, `Integrals` and `Model::new` to the trait, so that generic wrappers (the FMI
//! export, the application) serve every model.
//!
//! Printed on its own and appended to the module (it reads only the model's tables, none of
//! the expressions), so it stays independent of how the rest of the module is built.

use proc_macro2::TokenStream;
use quote::quote;

use crate::classify::Derived;
use crate::tables::TableEntry;

/// The SI base-unit exponents `(kg, m, s, rad)` of one unit name the DSL knows.
fn base_exponents(name: &str) -> Option<[i32; 4]> {
    Some(match name {
        "m" => [0, 1, 0, 0],
        "kg" => [1, 0, 0, 0],
        "s" => [0, 0, 1, 0],
        "N" => [1, 1, -2, 0],
        "J" => [1, 2, -2, 0],
        "Pa" => [1, -1, -2, 0],
        "rad" => [0, 0, 0, 1],
        "W" => [1, 2, -3, 0],
        "Hz" => [0, 0, -1, 0],
        _ => return None,
    })
}

/// The SI base-unit exponents `(kg, m, s, rad)` of a unit as written in a model
/// (`kg m^2 / s^2`, `N*m`, `1/m`: factors separated by spaces or `*`, at most one `/` after
/// which every factor is in the denominator). `None` for a unit the checker would have
/// refused (it never reaches here).
pub fn si_exponents(text: &str) -> Option<[i32; 4]> {
    let mut out = [0i32; 4];
    let (num, den) = match text.split_once('/') {
        Some((a, b)) => (a, Some(b)),
        None => (text, None),
    };
    for (part, sign) in [(num, 1), (den.unwrap_or(""), -1)] {
        for factor in part.split(|c: char| c.is_whitespace() || c == '*') {
            if factor.is_empty() || factor == "1" {
                continue;
            }
            let (name, exp) = match factor.split_once('^') {
                Some((n, e)) => (n, e.parse::<i32>().ok()?),
                None => (factor, 1),
            };
            let base = base_exponents(name)?;
            for (o, b) in out.iter_mut().zip(base) {
                *o += sign * exp * b;
            }
        }
    }
    Some(out)
}

fn quantity(item: &TableEntry) -> TokenStream {
    let name = &item.name;
    let unit = item.unit.as_deref().unwrap_or("").trim();
    let [kg, m, s, rad] = si_exponents(unit).unwrap_or([0; 4]).map(|e| {
        let lit = proc_macro2::Literal::i32_unsuffixed(e.abs());
        if e < 0 { quote!(-#lit) } else { quote!(#lit) }
    });
    let doc = item.doc.as_deref().unwrap_or("");
    quote! {
        Quantity::new(#name, #unit, SiUnit::new(#kg, #m, #s, #rad), #doc)
    }
}

/// The `impl flexdyn_runtime::GeneratedModel<N, P> for Model` item, printed.
pub fn contract_impl(d: &Derived) -> Result<String, String> {
    let description = d.description.as_deref().unwrap_or("");
    let params: Vec<TokenStream> = d.params.iter().map(quantity).collect();
    let coords: Vec<TokenStream> = d.coords.iter().map(quantity).collect();
    let prescribed: Vec<TokenStream> = d.prescribed.iter().map(quantity).collect();
    let families: Vec<&str> = d.bases.iter().map(|b| b.name.as_str()).collect();
    let modes = d
        .integrals
        .iter()
        .flat_map(|i| i.factors.iter())
        .map(|f| usize::try_from(f.mode).unwrap_or(0))
        .max()
        .unwrap_or(0);
    let modes = proc_macro2::Literal::usize_unsuffixed(modes);
    // Only a model with inputs or constraints gets these items (the trait's defaults say
    // "none"), so the modules of the other models are unchanged.
    let inputs = (!d.inputs.is_empty()).then(|| {
        let quantities: Vec<TokenStream> = d.inputs.iter().map(quantity).collect();
        quote! {
            const INPUT_QUANTITIES: &'static [Quantity] = &[#(#quantities),*];
        }
    });
    let inputs_mut = (!d.inputs.is_empty()).then(|| {
        quote! {
            fn inputs_mut(&mut self) -> &mut [f64] {
                &mut self.inputs
            }
        }
    });
    let constraints = (!d.constraints.is_empty()).then(|| {
        quote! {
            const CONSTRAINT_NAMES: &'static [&'static str] = &CONSTRAINTS;
        }
    });
    let tokens = quote! {
        use flexdyn_runtime::{Quantity, SiUnit};
        /// The contract every generated model fulfils: names, units and constructors for
        /// generic wrappers (the FMI export, the application).
        impl flexdyn_runtime::GeneratedModel<N, P> for Model {
            type Params = Params;
            type Integrals = Integrals;
            const NAME: &'static str = NAME;
            const DESCRIPTION: &'static str = #description;
            const PARAMETERS: &'static [Quantity] = &[#(#params),*];
            const COORDINATE_QUANTITIES: [Quantity; N] = [#(#coords),*];
            const PRESCRIBED_QUANTITIES: [Quantity; P] = [#(#prescribed),*];
            const BASIS_FAMILIES: &'static [&'static str] = &[#(#families),*];
            const MODES: usize = #modes;
            const INTEGRALS: &'static [&'static str] = &Integrals::NAMES;
            #inputs
            #constraints
            fn params_from_lookup(
                lookup: impl FnMut(&str) -> Option<f64>,
            ) -> Result<Params, ParamError> {
                Params::from_lookup(lookup)
            }
            fn param(params: &Params, name: &str) -> Option<f64> {
                params.get(name)
            }
            fn integrals_compute<S: ModeShapes + ?Sized>(
                params: &Params,
                shapes: &S,
            ) -> Result<Integrals, flexdyn_runtime::quadrature::QuadratureError> {
                Integrals::compute(params, shapes)
            }
            fn integrals_from_lookup(
                lookup: impl FnMut(&str) -> Option<f64>,
            ) -> Result<Integrals, ParamError> {
                Integrals::from_lookup(lookup)
            }
            fn build(params: Params, integrals: Integrals) -> Result<Self, DynamicsError> {
                Model::new(params, integrals)
            }
            fn params(&self) -> &Params {
                &self.params
            }
            #inputs_mut
        }
    };
    let file: syn::File =
        syn::parse2(tokens).map_err(|e| format!("contract impl does not parse: {e}"))?;
    Ok(prettyplease::unparse(&file))
}

#[cfg(test)]
mod tests {
    use super::si_exponents;

    #[test]
    fn units_in_si_base_units() {
        assert_eq!(si_exponents("kg"), Some([1, 0, 0, 0]));
        assert_eq!(si_exponents("N s/m"), Some([1, 0, -1, 0]));
        assert_eq!(si_exponents("m/s^2"), Some([0, 1, -2, 0]));
        assert_eq!(si_exponents("N m / rad"), Some([1, 2, -2, -1]));
        assert_eq!(si_exponents("kg m^2 / s^2"), Some([1, 2, -2, 0]));
        assert_eq!(si_exponents("N*m^2"), Some([1, 3, -2, 0]));
        assert_eq!(si_exponents("1/m"), Some([0, -1, 0, 0]));
        assert_eq!(si_exponents("1"), Some([0, 0, 0, 0]));
        assert_eq!(si_exponents(""), Some([0, 0, 0, 0]));
        assert_eq!(si_exponents("Pa"), Some([1, -1, -2, 0]));
        assert_eq!(si_exponents("rad/s"), Some([0, 0, -1, 1]));
        assert_eq!(si_exponents("furlong"), None);
    }
}
