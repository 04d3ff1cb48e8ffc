//! The `[flat]`, `[reference]` and `[tracking]` sections of a model file (format version 2,
//! `spec/model-format.md`).
//!
//! What the spec leaves open, settled here:
//! - `[flat] outputs` has one expression per input (flat outputs of a system with m inputs
//!   have m components), in the states and parameters; `names` are identifiers distinct from
//!   every state, input and parameter. `X_d1, X_d2, ...` (up to [`MAX_DERIVATIVE`]) are the
//!   derivatives of output `X`.
//! - `states` / `inputs` (the claimed parametrization) are optional but come together, one
//!   expression per state / input, in the output names, their derivatives and the parameters.
//! - `[reference]` needs `[flat]` and a top-level `time = "<name>"` (time may be used only where
//!   it is declared); `outputs` holds one expression per flat output in time and the parameters;
//!   `horizon = [t0, t1]` with `t0 < t1`, finite.
//! - `[tracking]` needs `[reference]`; `law` holds one expression per input in the states, the
//!   parameters, time and the reference names `X_r, X_r_d1, ...` (outputs and derivatives),
//!   `<state>_r`, `<input>_r`; `initial_errors` is a non-empty list of state offsets (one
//!   number per state each). A reference name that collides with a state, input or parameter
//!   name is an error.
//! - `[tracking] exact` (optional, beyond the spec): per flat output, the gains
//!   `[c_0, .., c_(k-1)]` of the error dynamics of the exact linearizing law derived from the
//!   model, `k` the output's relative degree (a count that does not match is an error naming
//!   the output); simulated from the same `initial_errors` as the analysis `tracking.exact`.
//!
//! Every misuse is an [`crate::Error::Input`] naming the file, line, column and key.

use std::ops::Range;

use toml::de::DeTable;

use super::{Ctx, Scope, Tree, Value};
use crate::Result;
use crate::expr::Expr;

/// Highest derivative order `X_dK` of an output (or reference output) that expressions may
/// name: far beyond the order of any flat map of a system of a dozen states.
pub const MAX_DERIVATIVE: usize = 12;

const FLAT_KEYS: [&str; 4] = ["names", "outputs", "states", "inputs"];
const REFERENCE_KEYS: [&str; 2] = ["outputs", "horizon"];
const TRACKING_KEYS: [&str; 3] = ["law", "initial_errors", "exact"];

/// `[flat]`: flat outputs and an optional claimed parametrization.
#[derive(Clone, Debug)]
pub struct FlatSpec {
    /// Names of the outputs (`X`, `Y`).
    pub names: Vec<String>,
    /// `y = h(x)`, expressions in the states `Var(0..n)`.
    pub outputs: Vec<Expr>,
    /// Claimed `x = phi(Y, Y', ...)` and `u = psi(...)`, in the jet variables: `Var(k * p + i)`
    /// is the k-th derivative of output `i` (`p` outputs, `k = 0..=MAX_DERIVATIVE`).
    pub parametrization: Option<Parametrization>,
    /// The source text of the outputs (for reports).
    pub output_text: Vec<String>,
}

/// A claimed parametrization (see [`FlatSpec::parametrization`]).
#[derive(Clone, Debug)]
pub struct Parametrization {
    pub states: Vec<Expr>,
    pub inputs: Vec<Expr>,
    /// Highest derivative order named.
    pub order: usize,
    pub state_text: Vec<String>,
    pub input_text: Vec<String>,
}

/// `[reference]`: `y_r(t)` on the horizon.
#[derive(Clone, Debug)]
pub struct ReferenceSpec {
    /// Expressions in `Var(0)` = time.
    pub outputs: Vec<Expr>,
    pub horizon: (f64, f64),
    pub text: Vec<String>,
    /// The name of time.
    pub time: String,
}

/// `[tracking]`: a law in the states and the reference, simulated from each initial error.
#[derive(Clone, Debug)]
pub struct TrackingSpec {
    /// One per input, in the layout of [`tracking_scope_names`].
    pub law: Vec<Expr>,
    pub initial_errors: Vec<Vec<f64>>,
    /// Highest reference-output derivative the law names.
    pub order: usize,
    pub text: Vec<String>,
    /// `exact` (optional, beyond the spec): per flat output, the gains `c_0 .. c_(k-1)` of the
    /// error dynamics `e^(k) + c_(k-1) e^(k-1) + ... + c_0 e = 0` of the exact linearizing law
    /// derived from the model ([`crate::flat::exact::ExactLaw`]), simulated from the same
    /// initial errors.
    pub exact: Option<Vec<Vec<f64>>>,
}

/// The three sections of a model file.
#[derive(Clone, Debug)]
pub struct FlatSections {
    pub flat: FlatSpec,
    pub reference: Option<ReferenceSpec>,
    pub tracking: Option<TrackingSpec>,
}

/// The jet variable names `X, Y, X_d1, Y_d1, ...` (index `k * p + i`) up to `MAX_DERIVATIVE`.
pub fn jet_names(names: &[String], suffix: &str) -> Vec<String> {
    let mut v = Vec::new();
    for k in 0..=MAX_DERIVATIVE {
        for n in names {
            if k == 0 {
                v.push(format!("{n}{suffix}"));
            } else {
                v.push(format!("{n}{suffix}_d{k}"));
            }
        }
    }
    v
}

/// Variable names of a tracking law: the states, time, the reference output jets
/// (`X_r, Y_r, X_r_d1, ...`), `<state>_r`, `<input>_r`.
pub fn tracking_scope_names(
    states: &[String],
    inputs: &[String],
    outputs: &[String],
    time: &str,
) -> Vec<String> {
    let mut v = states.to_vec();
    v.push(time.to_string());
    v.extend(jet_names(outputs, "_r"));
    v.extend(states.iter().map(|s| format!("{s}_r")));
    v.extend(inputs.iter().map(|s| format!("{s}_r")));
    v
}

/// Highest derivative order used among jet variables starting at `offset` (`p` per order).
pub fn used_order(exprs: &[Expr], offset: usize, p: usize) -> usize {
    let mut order = 0;
    for k in 0..=MAX_DERIVATIVE {
        for i in 0..p {
            if exprs.iter().any(|e| e.depends_on(offset + k * p + i)) {
                order = k;
            }
        }
    }
    order
}

impl Ctx<'_> {
    /// A list of expressions of the given length in `scope`; `(trees, texts)`.
    fn expressions(
        &self,
        v: &Value<'_>,
        key: &str,
        len: usize,
        of: &str,
        scope: &Scope,
    ) -> Result<(Vec<Tree>, Vec<String>)> {
        let items = self.array(v, key, "expressions (strings)")?;
        if items.len() != len {
            return Err(self.err(
                &v.span(),
                key,
                format!(
                    "expected {len} expressions (one per {of}), found {}",
                    items.len()
                ),
            ));
        }
        let mut trees = Vec::with_capacity(len);
        let mut texts = Vec::with_capacity(len);
        for (i, item) in items.iter().enumerate() {
            let k = format!("{key}[{i}]");
            trees.push(self.expression(item, &k, "", scope)?);
            texts.push(self.string(item, &k)?);
        }
        Ok((trees, texts))
    }

    /// The top-level `time` key, if present (a valid identifier).
    pub(super) fn time_name(&self, doc: &DeTable<'_>) -> Result<Option<(String, Range<usize>)>> {
        match doc.get("time") {
            Some(v) => {
                let s = self.string(v, "time")?;
                self.check_identifier(&s, &v.span(), "time")?;
                Ok(Some((s, v.span())))
            }
            None => Ok(None),
        }
    }

    /// Parse `[flat]`, `[reference]`, `[tracking]` (all optional; `None` without `[flat]`).
    pub(super) fn flat_sections(
        &self,
        doc: &DeTable<'_>,
        states: &[String],
        inputs: &[String],
        params: &[(String, f64)],
    ) -> Result<Option<FlatSections>> {
        let Some(fv) = doc.get("flat") else {
            for (sec, need) in [("reference", "[flat]"), ("tracking", "[reference]")] {
                if let Some(v) = doc.get(sec) {
                    return Err(self.err(
                        &v.span(),
                        sec,
                        format!("a [{sec}] section needs a {need} section"),
                    ));
                }
            }
            return Ok(None);
        };
        let flat = self.flat(fv, states, inputs, params)?;
        let time = self.time_name(doc)?;
        let mut taken: Vec<String> = states.iter().chain(inputs).cloned().collect();
        taken.extend(params.iter().map(|(p, _)| p.clone()));
        taken.extend(jet_names(&flat.names, ""));
        let reference = match doc.get("reference") {
            Some(rv) => {
                let Some((t, tspan)) = time.clone() else {
                    return Err(self.err(
                        &rv.span(),
                        "reference",
                        "a [reference] is a function of time: declare its name at the top level, e.g. time = \"t\"",
                    ));
                };
                if let Some(clash) = taken.iter().find(|n| **n == t) {
                    return Err(self.err(
                        &tspan,
                        "time",
                        format!("the name of time '{t}' is already used ('{clash}')"),
                    ));
                }
                Some(self.reference(rv, &flat, &t, params)?)
            }
            None => None,
        };
        let tracking = match doc.get("tracking") {
            Some(tv) => {
                let Some(r) = &reference else {
                    return Err(self.err(
                        &tv.span(),
                        "tracking",
                        "a [tracking] section needs a [reference] section",
                    ));
                };
                Some(self.tracking(tv, &flat, r, states, inputs, params)?)
            }
            None => None,
        };
        Ok(Some(FlatSections {
            flat,
            reference,
            tracking,
        }))
    }

    fn flat(
        &self,
        fv: &Value<'_>,
        states: &[String],
        inputs: &[String],
        params: &[(String, f64)],
    ) -> Result<FlatSpec> {
        let t = self.table(fv, "flat")?;
        self.known_keys(t, &FLAT_KEYS, "flat")?;
        let m = inputs.len();
        if m == 0 {
            return Err(self.err(
                &fv.span(),
                "flat",
                "flat outputs need inputs: this model has none",
            ));
        }
        let names_v = t.get("names").ok_or_else(|| {
            self.err(
                &fv.span(),
                "flat",
                "missing key 'names' (the names of the flat outputs)",
            )
        })?;
        let named = self.names(names_v, "flat.names")?;
        if named.len() != m {
            return Err(self.err(
                &names_v.span(),
                "flat.names",
                format!(
                    "expected {m} names (flat outputs have one component per input: {}), found {}",
                    inputs.join(", "),
                    named.len()
                ),
            ));
        }
        let mut taken: Vec<String> = states.iter().chain(inputs).cloned().collect();
        taken.extend(params.iter().map(|(p, _)| p.clone()));
        for (i, (s, span)) in named.iter().enumerate() {
            if taken.contains(s) || named[..i].iter().any(|(o, _)| o == s) {
                return Err(self.err(
                    span,
                    &format!("flat.names[{i}]"),
                    format!("the name '{s}' is already used; output names must differ from states, inputs, parameters and each other"),
                ));
            }
        }
        let names: Vec<String> = named.iter().map(|(s, _)| s.clone()).collect();
        let derived = jet_names(&names, "");
        for (i, (s, span)) in named.iter().enumerate() {
            let own: Vec<String> = (1..=MAX_DERIVATIVE).map(|k| format!("{s}_d{k}")).collect();
            if let Some(d) = own
                .iter()
                .find(|d| taken.contains(*d) || names.contains(*d))
            {
                return Err(self.err(
                    span,
                    &format!("flat.names[{i}]"),
                    format!("the derivative name '{d}' of '{s}' collides with another name"),
                ));
            }
        }
        let ov = t.get("outputs").ok_or_else(|| {
            self.err(
                &fv.span(),
                "flat",
                "missing key 'outputs' (the outputs as expressions in the states)",
            )
        })?;
        let sscope = Scope {
            vars: states.to_vec(),
            params: params.to_vec(),
        };
        let (trees, output_text) =
            self.expressions(ov, "flat.outputs", m, "flat output", &sscope)?;
        let outputs = trees.iter().map(Tree::to_expr).collect();
        let parametrization = match (t.get("states"), t.get("inputs")) {
            (None, None) => None,
            (Some(sv), None) => {
                return Err(self.err(
                    &sv.span(),
                    "flat.states",
                    "a claimed parametrization needs both 'states' and 'inputs'",
                ));
            }
            (None, Some(iv)) => {
                return Err(self.err(
                    &iv.span(),
                    "flat.inputs",
                    "a claimed parametrization needs both 'states' and 'inputs'",
                ));
            }
            (Some(sv), Some(iv)) => {
                let jscope = Scope {
                    vars: derived.clone(),
                    params: params.to_vec(),
                };
                let (st, state_text) =
                    self.expressions(sv, "flat.states", states.len(), "state", &jscope)?;
                let (it, input_text) = self.expressions(iv, "flat.inputs", m, "input", &jscope)?;
                let states: Vec<Expr> = st.iter().map(Tree::to_expr).collect();
                let inputs: Vec<Expr> = it.iter().map(Tree::to_expr).collect();
                let all: Vec<Expr> = states.iter().chain(&inputs).cloned().collect();
                Some(Parametrization {
                    order: used_order(&all, 0, m),
                    states,
                    inputs,
                    state_text,
                    input_text,
                })
            }
        };
        Ok(FlatSpec {
            names,
            outputs,
            parametrization,
            output_text,
        })
    }

    fn reference(
        &self,
        rv: &Value<'_>,
        flat: &FlatSpec,
        time: &str,
        params: &[(String, f64)],
    ) -> Result<ReferenceSpec> {
        let t = self.table(rv, "reference")?;
        self.known_keys(t, &REFERENCE_KEYS, "reference")?;
        let ov = t.get("outputs").ok_or_else(|| {
            self.err(
                &rv.span(),
                "reference",
                "missing key 'outputs' (one expression in time per flat output)",
            )
        })?;
        let scope = Scope {
            vars: vec![time.to_string()],
            params: params.to_vec(),
        };
        let (trees, text) = self.expressions(
            ov,
            "reference.outputs",
            flat.names.len(),
            "flat output",
            &scope,
        )?;
        let hv = t.get("horizon").ok_or_else(|| {
            self.err(
                &rv.span(),
                "reference",
                "missing key 'horizon' ([start, end] in time)",
            )
        })?;
        let h = self.numbers(hv, "reference.horizon", 2, "end of the horizon")?;
        if h[0] >= h[1] {
            return Err(self.err(
                &hv.span(),
                "reference.horizon",
                format!(
                    "the horizon [{}, {}] is empty: need start < end",
                    h[0], h[1]
                ),
            ));
        }
        Ok(ReferenceSpec {
            outputs: trees.iter().map(Tree::to_expr).collect(),
            horizon: (h[0], h[1]),
            text,
            time: time.to_string(),
        })
    }

    fn tracking(
        &self,
        tv: &Value<'_>,
        flat: &FlatSpec,
        reference: &ReferenceSpec,
        states: &[String],
        inputs: &[String],
        params: &[(String, f64)],
    ) -> Result<TrackingSpec> {
        let t = self.table(tv, "tracking")?;
        self.known_keys(t, &TRACKING_KEYS, "tracking")?;
        let names = tracking_scope_names(states, inputs, &flat.names, &reference.time);
        let mut taken: Vec<String> = states.iter().chain(inputs).cloned().collect();
        taken.extend(params.iter().map(|(p, _)| p.clone()));
        taken.extend(jet_names(&flat.names, ""));
        taken.push(reference.time.clone());
        let n = states.len();
        if let Some(c) = names[n + 1..].iter().find(|s| taken.contains(*s)) {
            return Err(self.err(
                &tv.span(),
                "tracking",
                format!("the reference name '{c}' collides with a name of the model; rename that state, input, parameter or output"),
            ));
        }
        let lv = t.get("law").ok_or_else(|| {
            self.err(
                &tv.span(),
                "tracking",
                "missing key 'law' (one expression per input)",
            )
        })?;
        let scope = Scope {
            vars: names,
            params: params.to_vec(),
        };
        let (trees, text) = self.expressions(lv, "tracking.law", inputs.len(), "input", &scope)?;
        let law: Vec<Expr> = trees.iter().map(Tree::to_expr).collect();
        let ev = t.get("initial_errors").ok_or_else(|| {
            self.err(
                &tv.span(),
                "tracking",
                "missing key 'initial_errors' (a list of state offsets)",
            )
        })?;
        let items = self.array(
            ev,
            "tracking.initial_errors",
            "state offsets (arrays of numbers)",
        )?;
        if items.is_empty() {
            return Err(self.err(
                &ev.span(),
                "tracking.initial_errors",
                "give at least one initial error",
            ));
        }
        let initial_errors = items
            .iter()
            .enumerate()
            .map(|(i, v)| self.numbers(v, &format!("tracking.initial_errors[{i}]"), n, "state"))
            .collect::<Result<Vec<_>>>()?;
        let exact = match t.get("exact") {
            None => None,
            Some(v) => Some(self.exact_gains(v, flat.names.len())?),
        };
        Ok(TrackingSpec {
            order: used_order(&law, n + 1, flat.names.len()),
            law,
            initial_errors,
            text,
            exact,
        })
    }

    /// `[tracking] exact`: one non-empty list of finite numbers per flat output.
    fn exact_gains(&self, v: &Value<'_>, outputs: usize) -> Result<Vec<Vec<f64>>> {
        let items = self.array(v, "tracking.exact", "one list of gains per flat output")?;
        if items.len() != outputs {
            return Err(self.err(
                &v.span(),
                "tracking.exact",
                format!(
                    "give one list of gains per flat output ({outputs}), found {}",
                    items.len()
                ),
            ));
        }
        items
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let key = format!("tracking.exact[{i}]");
                let len = self.array(g, &key, "gains (numbers)")?.len();
                if len == 0 {
                    return Err(self.err(&g.span(), &key, "give at least one gain"));
                }
                self.numbers(g, &key, len, "gain")
            })
            .collect()
    }
}
