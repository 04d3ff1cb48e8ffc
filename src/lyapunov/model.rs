//! From model files (`[roa]`, `spec/model-format.md`) to the ROA analysis: symbolic
//! expressions ([`crate::expr::Expr`]) to exact polynomials, and the `lyapunov.roa` claim.

use super::exact;
use super::poly::Poly;
use super::roa::LevelOutcome;
use super::roa::{self, RoaSpec};
use crate::config::RunConfig;
use crate::expr::{Expr, Node};
use crate::model_file::ModelFile;
use crate::results::{Claim, Part};
use num_traits::{ToPrimitive, Zero};

/// An expression that is not a polynomial in the states (the offending construct, in words).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("not polynomial: {0}")]
pub struct NotPolynomial(pub String);

/// The exact polynomial of `e` in `n_states` variables. `Var(i)` with `i >= n_states` is input
/// `i - n_states`, replaced by the constant `inputs[i - n_states]` (the equilibrium input).
/// Constants convert exactly; division only by a nonzero constant; powers only with constant
/// non-negative integer exponents.
///
/// # Errors
/// [`NotPolynomial`] for functions, `atan2`, division by a non-constant, other powers, or a
/// non-finite constant.
pub fn poly_from_expr(e: &Expr, n_states: usize, inputs: &[f64]) -> Result<Poly, NotPolynomial> {
    let rec = |x: &Expr| poly_from_expr(x, n_states, inputs);
    let constant = |c: f64| {
        exact::exact(c)
            .map(|q| Poly::constant(n_states, q))
            .ok_or_else(|| NotPolynomial(format!("non-finite constant {c}")))
    };
    let as_constant = |p: &Poly| -> Option<f64> {
        if p.terms().keys().all(|m| m.iter().all(|&k| k == 0)) {
            Some(p.coeff(&vec![0; n_states]).to_f64().unwrap_or(f64::NAN))
        } else {
            None
        }
    };
    Ok(match e.node() {
        Node::Const(c) => constant(*c)?,
        Node::Var(i) if *i < n_states => Poly::var(n_states, *i),
        Node::Var(i) => match inputs.get(i - n_states) {
            Some(&u) => constant(u)?,
            None => {
                return Err(NotPolynomial(format!(
                    "variable {i} is neither state nor input"
                )));
            }
        },
        Node::Add(a, b) => &rec(a)? + &rec(b)?,
        Node::Sub(a, b) => &rec(a)? - &rec(b)?,
        Node::Mul(a, b) => rec(a)?.mul(&rec(b)?),
        Node::Neg(a) => &Poly::zero(n_states) - &rec(a)?,
        Node::Div(a, b) => {
            let d = rec(b)?;
            let dc = d.coeff(&vec![0; n_states]);
            if as_constant(&d).is_none() || dc.is_zero() {
                return Err(NotPolynomial("division by a non-constant or zero".into()));
            }
            rec(a)?.scale(&(exact::Q::from_integer(1.into()) / dc))
        }
        Node::Powi(a, k) => {
            if *k < 0 {
                return Err(NotPolynomial(format!("negative power {k}")));
            }
            rec(a)?.pow(*k as u32)
        }
        Node::Pow(a, b) => {
            let bp = rec(b)?;
            match as_constant(&bp) {
                Some(k) if k >= 0.0 && k.fract() == 0.0 && k <= 64.0 => rec(a)?.pow(k as u32),
                _ => {
                    return Err(NotPolynomial(
                        "power with a non-integer or non-constant exponent".into(),
                    ));
                }
            }
        }
        Node::Func(f, _) => return Err(NotPolynomial(format!("function {}", f.name()))),
        Node::Atan2(_, _) => return Err(NotPolynomial("atan2".into())),
        Node::Cmp(..) | Node::If(..) => {
            return Err(NotPolynomial("comparison or if(...)".into()));
        }
    })
}

/// The `lyapunov.roa` claim of a model file with a `[roa]` section (`None` without one).
///
/// # Errors
/// [`crate::Error::Input`] (exit status 2) for non-polynomial dynamics or candidate, else as
/// [`roa::roa_claim`].
pub fn roa_claim_for_model(model: &ModelFile, cfg: &RunConfig) -> crate::Result<Option<Claim>> {
    Ok(roa_part_for_model(model, cfg)?.claims.into_iter().next())
}

/// The `lyapunov.roa` claim and, for 2 and 3 states with a validated level, the figure of the
/// certified set against the true region ([`super::figure`]). Empty without a `[roa]` section.
///
/// # Errors
/// As [`roa_claim_for_model`].
pub fn roa_part_for_model(model: &ModelFile, cfg: &RunConfig) -> crate::Result<Part> {
    let Some(spec) = &model.roa else {
        return Ok(Part::default());
    };
    let sys = &model.system;
    let n = sys.states.len();
    let input_err = |what: &str, e: NotPolynomial| {
        crate::Error::Input(format!(
            "{}: [roa] needs polynomial {what}: {e}",
            model.path
        ))
    };
    let f: Vec<Poly> = sys
        .f
        .iter()
        .map(|e| poly_from_expr(e, n, &sys.u_eq).map_err(|e| input_err("dynamics", e)))
        .collect::<Result<_, _>>()?;
    let lyapunov = match &spec.lyapunov {
        Some(v) => Some(poly_from_expr(v, n, &[]).map_err(|e| input_err("lyapunov", e))?),
        None => None,
    };
    let rspec = RoaSpec {
        lyapunov,
        lyapunov_degree: spec.lyapunov_degree,
        multiplier_degree: spec.multiplier_degree,
        equilibrium: sys.x_eq.clone(),
    };
    let rep = roa::roa(&f, &rspec, cfg)?;
    let mut part = Part::default();
    part.claims.push(roa::claim_of(&rep, &sys.states, &rspec));
    if let LevelOutcome::Validated(c) = &rep.outcome {
        let eq = if rspec.equilibrium.is_empty() {
            vec![0.0; n]
        } else {
            rspec.equilibrium.clone()
        };
        let title = format!("{}: certified region of attraction", sys.name);
        part.figures.extend(super::figure::roa_figure(
            &rep.field,
            &rep.v,
            c.level_f64,
            &eq,
            &sys.states,
            &title,
        ));
    }
    Ok(part)
}
