//! Reading and validating a spec: from the spanned TOML tree to a [`Spec`].

use super::tree::{LineIndex, Node, Value};
use super::*;
use crate::algebra::expr::EvalError;
use std::io::Read;
use std::ops::Range;
use SpecErrorKind as K;

#[path = "names.rs"]
pub(super) mod names;

const TOP_KEYS: &[&str] = &[
    "name",
    "synthesis",
    "parameters",
    "states",
    "values",
    "system",
    "poles",
    "control_poles",
    "description",
    "meta",
    "emit",
    "names",
    "noise",
    "inputs",
    "initial",
    "envelope",
    "cost",
];
const EMIT_KEYS: &[&str] = &[
    "estimator",
    "bound",
    "prefix",
    "float64",
    "float32",
    "types_header",
    "header_only",
    "guard_bits_f64",
    "guard_bits_f32",
    "c_standard",
    "languages",
    "crate",
    "pole_sets",
    "control_pole_sets",
    "precisions",
    "general",
    "envelope",
    "step",
    "values_header",
];
const SYSTEM_KEYS: &[&str] = &[
    "A",
    "B",
    "C",
    "continuous",
    "discretization",
    "step",
    "reference",
];
const POLE_KEYS: &[&str] = &[
    "name",
    "values",
    "symbols",
    "coefficients",
    "arguments",
    "description",
    "allow_unstable",
    "assign",
    "robust",
];

/// Every fixed key list the loader refuses unknown keys against, by the
/// table it belongs to (`""` is the top level, `poles` each `[[poles]]`
/// table): the one list both the loader and the test that keeps
/// docs/spec-reference.md complete read. The tables keyed by the spec's
/// own names (`[values]`, `[initial]`, `[names]`, `[envelope]`, `[meta]`)
/// have no fixed keys.
pub const KNOWN_KEYS: &[(&str, &[&str])] = &[
    ("", TOP_KEYS),
    ("emit", EMIT_KEYS),
    ("system", SYSTEM_KEYS),
    ("poles", POLE_KEYS),
    ("cost", cost::COST_KEYS),
    ("noise", noise::NOISE_KEYS),
];

pub(super) type Res<T> = Result<T, SpecError>;

#[path = "assign.rs"]
mod assign;
#[path = "cost.rs"]
mod cost;
#[path = "envelope.rs"]
mod envelope;
#[path = "noise.rs"]
mod noise;

fn file_error(path: &Path, kind: SpecErrorKind, message: String) -> SpecError {
    SpecError {
        file: path.to_path_buf(),
        line: None,
        key: String::new(),
        message,
        kind,
    }
}

pub(super) fn load(path: &Path) -> Res<Spec> {
    let file = std::fs::File::open(path)
        .map_err(|e| file_error(path, K::Io, format!("cannot open the spec: {e}")))?;
    // Read at most one byte more than the limit: a huge file (or a device that
    // never ends) is refused without reading it whole.
    let mut buf = Vec::new();
    file.take(MAX_SPEC_BYTES + 1)
        .read_to_end(&mut buf)
        .map_err(|e| file_error(path, K::Io, format!("cannot read the spec: {e}")))?;
    if buf.len() as u64 > MAX_SPEC_BYTES {
        return Err(too_large(path));
    }
    let text = String::from_utf8(buf).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let prefix = std::str::from_utf8(&e.as_bytes()[..good]).unwrap_or("");
        let line = LineIndex::new(prefix).line(good);
        SpecError {
            line: Some(line),
            ..file_error(
                path,
                K::NotUtf8,
                format!(
                    "the file is not valid UTF-8 (byte {} of the file); TOML files must be UTF-8",
                    good + 1
                ),
            )
        }
    })?;
    from_str(path, &text)
}

fn too_large(path: &Path) -> SpecError {
    file_error(
        path,
        K::TooLarge,
        format!(
            "the file is larger than {} MiB; refusing to parse it",
            MAX_SPEC_BYTES >> 20
        ),
    )
}

pub(super) fn from_str(path: &Path, text: &str) -> Res<Spec> {
    if text.len() as u64 > MAX_SPEC_BYTES {
        return Err(too_large(path));
    }
    let lines = LineIndex::new(text);
    let root: Node = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| lines.line(s.start));
        SpecError {
            line,
            ..file_error(
                path,
                K::Syntax,
                format!("TOML syntax error: {}", e.message().trim()),
            )
        }
    })?;
    let mut b = Builder {
        file: path,
        text,
        lines: &lines,
        key_lines: BTreeMap::new(),
    };
    b.spec(root)
}

/// The entries of one TOML table, taken one by one as they are validated.
pub(super) struct Fields {
    pub(super) path: String,
    pub(super) line: Option<usize>,
    pub(super) entries: Vec<(String, Node)>,
}

impl Fields {
    pub(super) fn take(&mut self, key: &str) -> Option<Node> {
        let i = self.entries.iter().position(|(k, _)| k == key)?;
        Some(self.entries.remove(i).1)
    }

    pub(super) fn key(&self, key: &str) -> String {
        join(&self.path, key)
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// Which symbols an expression may mention.
#[derive(Clone, Copy)]
pub(super) enum Scope<'a> {
    /// Entries, `step`, coefficients: the parameters.
    Parameters(&'a [String]),
    /// Pole values: the parameters, never pole symbols.
    PoleValues(&'a [String]),
}

pub(super) struct Builder<'a> {
    pub(super) file: &'a Path,
    pub(super) text: &'a str,
    pub(super) lines: &'a LineIndex,
    pub(super) key_lines: BTreeMap<String, usize>,
}

impl Builder<'_> {
    pub(super) fn line(&self, span: &Option<Range<usize>>) -> Option<usize> {
        span.as_ref().map(|s| self.lines.line(s.start))
    }

    pub(super) fn err(
        &self,
        kind: SpecErrorKind,
        key: &str,
        line: Option<usize>,
        message: String,
    ) -> SpecError {
        SpecError {
            file: self.file.to_path_buf(),
            line,
            key: key.to_string(),
            message,
            kind,
        }
    }

    pub(super) fn at(
        &self,
        kind: SpecErrorKind,
        key: &str,
        node: &Node,
        message: String,
    ) -> SpecError {
        let line = self
            .line(&node.span)
            .or_else(|| self.key_lines.get(key).copied());
        self.err(kind, key, line, message)
    }

    pub(super) fn record(&mut self, key: &str, line: Option<usize>) {
        if let Some(l) = line {
            self.key_lines.entry(key.to_string()).or_insert(l);
        }
    }

    pub(super) fn wrong_type(&self, key: &str, node: &Node, expected: &str) -> SpecError {
        let hint = match node.value {
            Value::Int(_) | Value::Float(_) if expected.contains("string") => {
                " (write numbers as strings, e.g. \"0.5\": they are read exactly)"
            }
            _ => "",
        };
        self.at(
            K::WrongType,
            key,
            node,
            format!(
                "expected {expected}, found {}{hint}",
                node.value.type_name()
            ),
        )
    }

    /// Opens a table, rejecting keys outside `allowed` and recording key lines.
    pub(super) fn table(
        &mut self,
        node: Node,
        path: &str,
        allowed: Option<&[&str]>,
    ) -> Res<Fields> {
        let line = self
            .line(&node.span)
            .or_else(|| self.key_lines.get(path).copied());
        let Value::Table(raw) = node.value else {
            return Err(self.wrong_type(path, &node, "a table"));
        };
        let mut entries = Vec::with_capacity(raw.len());
        let mut first_line = None;
        for (k, v) in raw {
            let name = k.key_str().to_string();
            let key = join(path, &name);
            let kline = self.line(&k.span).or_else(|| self.line(&v.span));
            first_line = first_line.or(kline);
            self.record(&key, kline);
            if let Some(allowed) = allowed {
                if !allowed.contains(&name.as_str()) {
                    let list = allowed.iter().map(|a| format!("`{a}`")).collect::<Vec<_>>();
                    return Err(self.err(
                        K::UnknownKey,
                        &key,
                        kline,
                        format!("unknown key `{name}`; expected one of {}", list.join(", ")),
                    ));
                }
            }
            entries.push((name, v));
        }
        // A table without a span of its own (dotted keys, inline tables in
        // some positions) is located by its first key.
        // The root has no line: a key missing there is missing from the file.
        let line = if path.is_empty() {
            None
        } else {
            line.or(first_line)
        };
        if let Some(l) = line {
            if !path.is_empty() {
                self.record(path, Some(l));
            }
        }
        Ok(Fields {
            path: path.to_string(),
            line,
            entries,
        })
    }

    pub(super) fn required(&self, f: &mut Fields, key: &str, what: &str) -> Res<Node> {
        f.take(key).ok_or_else(|| {
            self.err(
                K::MissingKey,
                &f.key(key),
                f.line,
                format!("missing required key `{key}` ({what})"),
            )
        })
    }

    pub(super) fn string(&self, node: &Node, key: &str) -> Res<String> {
        match &node.value {
            Value::Str(s) => Ok(s.clone()),
            _ => Err(self.wrong_type(key, node, "a string")),
        }
    }

    pub(super) fn array(&self, node: Node, key: &str, expected: &str) -> Res<Vec<Node>> {
        match node.value {
            Value::Array(items) => Ok(items),
            _ => Err(self.wrong_type(key, &node, expected)),
        }
    }

    pub(super) fn identifier(
        &self,
        node: &Node,
        key: &str,
        role: IdentRole,
        what: &str,
    ) -> Res<String> {
        let name = self.string(node, key)?;
        check_identifier(&name, role).map_err(|e| {
            let kind = if e.is_syntax() {
                K::InvalidIdentifier
            } else {
                K::ReservedIdentifier
            };
            self.at(
                kind,
                key,
                node,
                format!("{what} `{}` {e}", name.escape_default()),
            )
        })?;
        Ok(name)
    }

    /// A list of distinct identifiers.
    pub(super) fn names(
        &mut self,
        node: Node,
        key: &str,
        role: IdentRole,
        what: &str,
    ) -> Res<Vec<String>> {
        let items = self.array(node, key, "an array of strings")?;
        let mut out: Vec<String> = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            let k = format!("{key}[{i}]");
            self.record(&k, self.line(&item.span));
            let name = self.identifier(item, &k, role, what)?;
            if let Some(j) = out.iter().position(|o| *o == name) {
                return Err(self.at(
                    K::DuplicateName,
                    &k,
                    item,
                    format!("{what} `{name}` appears twice (also at {key}[{j}])"),
                ));
            }
            out.push(name);
        }
        Ok(out)
    }

    /// An expression given as a TOML string.
    pub(super) fn expr(&self, node: &Node, key: &str, scope: Scope<'_>, what: &str) -> Res<Expr> {
        let text = self.string(node, key)?;
        let e = parse_bounded(&text)
            .map_err(|(kind, msg)| self.at(kind, key, node, format!("{what}: {msg}")))?;
        for s in e.symbols() {
            let (known, only) = match scope {
                Scope::Parameters(p) => (p.iter().any(|q| q == s), "the parameters"),
                Scope::PoleValues(p) => (
                    p.iter().any(|q| q == s),
                    "the parameters (never pole symbols)",
                ),
            };
            if !known {
                let params = match scope {
                    Scope::Parameters(p) | Scope::PoleValues(p) => p,
                };
                let list = if params.is_empty() {
                    "none are declared".to_string()
                } else {
                    format!("declared: {}", params.join(", "))
                };
                return Err(self.at(
                    K::UnknownSymbol,
                    key,
                    node,
                    format!("{what}: unknown symbol `{s}`; it may mention only {only} ({list})"),
                ));
            }
        }
        Ok(e)
    }

    /// A matrix of expression strings; `what` names it in messages ("A").
    pub(super) fn matrix(
        &mut self,
        node: Node,
        key: &str,
        params: &[String],
    ) -> Res<Vec<Vec<Expr>>> {
        let rows = self.array(node, key, "an array of rows (arrays of strings)")?;
        let mut out: Vec<Vec<Expr>> = Vec::with_capacity(rows.len());
        for (i, row) in rows.into_iter().enumerate() {
            let rkey = format!("{key}[{i}]");
            self.record(&rkey, self.line(&row.span));
            let span = row.span.clone();
            let entries = self.array(row, &rkey, "a row (an array of strings)")?;
            if let Some(first) = out.first() {
                if entries.len() != first.len() {
                    return Err(self.err(
                        K::RaggedMatrix,
                        &rkey,
                        self.line(&span),
                        format!(
                            "row {} has {} entries but row 1 has {}: all rows must have the same length",
                            i + 1,
                            entries.len(),
                            first.len()
                        ),
                    ));
                }
            }
            let mut r = Vec::with_capacity(entries.len());
            for (j, entry) in entries.iter().enumerate() {
                let ekey = format!("{rkey}[{j}]");
                self.record(&ekey, self.line(&entry.span));
                let what = format!("entry (row {}, column {})", i + 1, j + 1);
                r.push(self.expr(entry, &ekey, Scope::Parameters(params), &what)?);
            }
            out.push(r);
        }
        Ok(out)
    }

    fn spec(&mut self, root: Node) -> Res<Spec> {
        let mut top = self.table(root, "", Some(TOP_KEYS))?;
        if let Some(d) = top.take("description") {
            self.string(&d, "description")?;
        }
        if let Some(m) = top.take("meta") {
            self.table(m, "meta", None)?;
        }

        let name_node =
            self.required(&mut top, "name", "the identifier prefix of generated code")?;
        let name = self.identifier(&name_node, "name", IdentRole::SpecName, "spec name")?;

        let syn_node = self.required(&mut top, "synthesis", "\"observer\" or \"controller\"")?;
        let synthesis = match self.string(&syn_node, "synthesis")?.as_str() {
            "observer" => Synthesis::Observer,
            "controller" => Synthesis::Controller,
            other => {
                return Err(self.at(
                    K::BadSynthesis,
                    "synthesis",
                    &syn_node,
                    format!(
                        "`{}` is not a synthesis; expected \"observer\" or \"controller\"",
                        other.escape_default()
                    ),
                ))
            }
        };

        let par_node = self.required(
            &mut top,
            "parameters",
            "the ordered list of symbolic parameters",
        )?;
        let parameters = self.names(par_node, "parameters", IdentRole::Argument, "parameter")?;

        let states = match top.take("states") {
            Some(s) => Some(self.names(s, "states", IdentRole::State, "state name")?),
            None => None,
        };

        let values = match top.take("values") {
            Some(v) => self.values(v, &parameters)?,
            None => Vec::new(),
        };

        let sys_node = self.required(&mut top, "system", "the [system] table with A and C or B")?;
        let system = self.system(sys_node, synthesis, &parameters)?;
        let n = system.a.len();

        if let Some(states) = &states {
            if states.len() != n {
                let line = self.key_lines.get("states").copied();
                return Err(self.err(
                    K::DimensionMismatch,
                    "states",
                    line,
                    format!("{} state names given but A is {n}×{n}", states.len()),
                ));
            }
        }

        let inputs_node = top.take("inputs");
        let model = self.model(system.c, system.b, inputs_node, synthesis)?;
        let initial = match top.take("initial") {
            Some(node) => self.initial(node, states.as_deref(), n)?,
            None => Vec::new(),
        };

        let poles_node = self.required(&mut top, "poles", "at least one [[poles]] table")?;
        let io: &[Vec<Expr>] = match &model {
            Model::Observer { c, .. } => c,
            Model::Controller { b } => b,
        };
        let pole_sets = self.pole_sets(
            poles_node,
            PoleTable::Poles,
            &name,
            &parameters,
            n,
            (&system.a, io, synthesis),
        )?;
        let control_poles = match top.take("control_poles") {
            Some(node) => self.control_poles(node, &name, &parameters, &system.a, &model)?,
            None => Vec::new(),
        };
        let reference = system
            .reference
            .as_ref()
            .map(|node| self.reference(node, &model, &control_poles))
            .transpose()?;
        // Names and the envelope may mention the symbols of either kind.
        let every_set: Vec<PoleSet> = pole_sets.iter().chain(&control_poles).cloned().collect();
        let names = match top.take("names") {
            Some(t) => self.named_quantities(t, &parameters, &every_set)?,
            None => Vec::new(),
        };
        let emit = match top.take("emit") {
            Some(e) => self.emit(e, &pole_sets, &control_poles, !values.is_empty(), synthesis)?,
            None => EmitOptions::default(),
        };
        let m = match &model {
            Model::Observer { c, .. } => c.len(),
            Model::Controller { .. } => 0,
        };
        let noise = match top.take("noise") {
            Some(v) => Some(self.noise(v, synthesis, &parameters, n, m)?),
            None => None,
        };
        let cost = match top.take("cost") {
            Some(v) => {
                let p = match &model {
                    Model::Controller { b } => b.first().map_or(0, Vec::len),
                    Model::Observer { .. } => 0,
                };
                Some(self.cost(v, synthesis, &parameters, n, p)?)
            }
            None => None,
        };
        // The exponential arguments of a hold end the parameters: the
        // envelope may bound them like any argument.
        let mut parameters = parameters;
        if let Some(d) = &system.discretization {
            parameters.extend(d.exponentials.iter().map(|e| e.name.clone()));
        }
        let envelope = match top.take("envelope") {
            Some(e) => {
                let states = states
                    .clone()
                    .unwrap_or_else(|| super::default_state_names(n));
                let inputs: Vec<String> = match &model {
                    Model::Observer {
                        inputs: Some(i), ..
                    } => i.names.clone(),
                    _ => Vec::new(),
                };
                let step = (synthesis == Synthesis::Observer).then_some((&states[..], &inputs[..]));
                self.envelope(e, &parameters, &every_set, step)?
            }
            None => Envelope::default(),
        };
        self.check_selection(&emit.selection, synthesis, &envelope)?;
        if !envelope.is_empty() {
            // The fast paths over the envelope have the longest names.
            let tables = [
                (PoleTable::Poles, &pole_sets),
                (PoleTable::Control, &control_poles),
            ];
            for (table, sets) in tables {
                for (i, set) in sets.iter().enumerate() {
                    let func = format!(
                        "{name}_{}{}_envelope_f32",
                        table.function_prefix(),
                        set.name
                    );
                    if func.len() > ident::MAX_IDENT_LEN {
                        let key = format!("{}[{i}].name", table.key());
                        let line = self.key_lines.get(&key).copied();
                        return Err(self.err(
                            K::InvalidIdentifier,
                            &key,
                            line,
                            format!(
                            "the generated function `{func}` (the fast path over the envelope) \
                             would be {} characters long (at most {})",
                            func.len(),
                            ident::MAX_IDENT_LEN
                        ),
                        ));
                    }
                }
            }
        }

        Ok(Spec {
            path: self.file.to_path_buf(),
            source: self.text.to_string(),
            name,
            synthesis,
            parameters,
            values,
            states,
            a: system.a,
            model,
            initial,
            discretization: system.discretization,
            pole_sets,
            control_poles,
            reference,
            names,
            emit,
            noise,
            cost,
            envelope,
            key_lines: std::mem::take(&mut self.key_lines),
        })
    }

    /// `[system] reference = k`: output k (1-based, row k of C) is the one
    /// the feed-forward N̄ gives unit DC gain from r. It needs C (an
    /// observer spec), a control law to feed into (`[[control_poles]]`),
    /// and one input, where N̄ is the unique scalar making the DC gain 1.
    fn reference(&self, node: &Node, model: &Model, control: &[PoleSet]) -> Res<usize> {
        let key = "system.reference";
        let fail = |message: String| Err(self.at(K::BadReference, key, node, message));
        let Model::Observer { c, inputs } = model else {
            return fail(
                "a controller spec has no C, so no output to track; declare the reference in an \
                 observer spec with `B` and [[control_poles]]"
                    .into(),
            );
        };
        let m = c.len();
        let k = match node.value {
            Value::Int(k) if (1..=m as i64).contains(&k) => k as usize - 1,
            Value::Int(k) => {
                return fail(format!(
                    "output {k} does not exist: C has {m} row{} (outputs are numbered from 1)",
                    if m == 1 { "" } else { "s" }
                ))
            }
            _ => {
                return Err(self.wrong_type(
                    key,
                    node,
                    "an integer (the 1-based row of C to track)",
                ))
            }
        };
        if control.is_empty() {
            return fail(
                "a reference feeds forward into the control law u = K x̂ + N̄ r, but the spec \
                 has no [[control_poles]]"
                    .into(),
            );
        }
        let p = inputs
            .as_ref()
            .map_or(0, |i| i.b.first().map_or(0, Vec::len));
        if p != 1 {
            return fail(format!(
                "N̄ is defined for one input, where it is the unique scalar giving unit DC gain \
                 from r to one output; this system has {p} inputs"
            ));
        }
        Ok(k)
    }

    /// The `[emit]` selection's checks that need the whole spec: `envelope
    /// = true` needs an `[envelope]`, `step = true` an observer, and the
    /// selection must write at least one function. Each error is at the
    /// key that makes the selection impossible.
    fn check_selection(
        &self,
        sel: &Selection,
        synthesis: Synthesis,
        envelope: &Envelope,
    ) -> Res<()> {
        let fail = |key: &str, message: String| {
            let line = self.key_lines.get(key).copied();
            Err(self.err(K::BadEmitOption, key, line, message))
        };
        if sel.envelope == Some(true) && envelope.is_empty() {
            return fail(
                "emit.envelope",
                "envelope = true selects the fast paths over the [envelope], but the spec has \
                 no [envelope] table"
                    .to_string(),
            );
        }
        if sel.step == Some(true) && synthesis != Synthesis::Observer {
            return fail(
                "emit.step",
                "step = true selects the observer update, but a controller has none".to_string(),
            );
        }
        let fast = sel.envelope(!envelope.is_empty());
        if !sel.general && !fast && !sel.step(synthesis) {
            // The key that removed the last kind of function.
            let key = if sel.step == Some(false) {
                "emit.step"
            } else if sel.envelope == Some(false) {
                "emit.envelope"
            } else {
                "emit.general"
            };
            return fail(
                key,
                format!(
                    "the selection writes no function: general = false, {} and {}",
                    if envelope.is_empty() {
                        "no [envelope] for fast paths"
                    } else {
                        "envelope = false"
                    },
                    if synthesis == Synthesis::Observer {
                        "step = false"
                    } else {
                        "a controller has no observer update"
                    }
                ),
            );
        }
        Ok(())
    }

    /// The `[emit]` selection keys (`pole_sets`, `precisions`, `general`,
    /// `envelope`, `step`) of the table `f`.
    fn selection(
        &mut self,
        f: &mut Fields,
        pole_sets: &[PoleSet],
        control_poles: &[PoleSet],
    ) -> Res<Selection> {
        let mut sel = Selection::default();
        if let Some(n) = f.take("pole_sets") {
            sel.pole_sets = Some(self.set_list(n, "emit.pole_sets", pole_sets)?);
        }
        if let Some(n) = f.take("control_pole_sets") {
            if control_poles.is_empty() {
                return Err(self.at(
                    K::BadEmitOption,
                    "emit.control_pole_sets",
                    &n,
                    "the spec has no [[control_poles]] to select".to_string(),
                ));
            }
            sel.control_pole_sets =
                Some(self.set_list(n, "emit.control_pole_sets", control_poles)?);
        }
        if let Some(n) = f.take("precisions") {
            let items = self.array(n.clone(), "emit.precisions", "an array of \"f64\", \"f32\"")?;
            if items.is_empty() {
                return Err(self.at(
                    K::BadEmitOption,
                    "emit.precisions",
                    &n,
                    "the selection is empty: give \"f64\", \"f32\" or both".to_string(),
                ));
            }
            let (mut f64, mut f32) = (false, false);
            for (i, item) in items.iter().enumerate() {
                let key = format!("emit.precisions[{i}]");
                let slot = match self.string(item, &key)?.as_str() {
                    "f64" => &mut f64,
                    "f32" => &mut f32,
                    other => {
                        return Err(self.at(
                            K::BadEmitOption,
                            &key,
                            item,
                            format!(
                                "`{}` is not a precision; expected \"f64\" or \"f32\"",
                                other.escape_default()
                            ),
                        ))
                    }
                };
                if *slot {
                    return Err(self.at(
                        K::BadEmitOption,
                        &key,
                        item,
                        "precision given twice".to_string(),
                    ));
                }
                *slot = true;
            }
            sel.f64 = f64;
            sel.f32 = f32;
        }
        if let Some(n) = f.take("general") {
            sel.general = self.boolean(&n, "emit.general")?;
        }
        if let Some(n) = f.take("envelope") {
            sel.envelope = Some(self.boolean(&n, "emit.envelope")?);
        }
        if let Some(n) = f.take("step") {
            sel.step = Some(self.boolean(&n, "emit.step")?);
        }
        Ok(sel)
    }

    /// A list of names of `sets` at `key` (`emit.pole_sets`,
    /// `emit.control_pole_sets`), each once, returned in spec order.
    fn set_list(&mut self, n: Node, key: &str, sets: &[PoleSet]) -> Res<Vec<String>> {
        let items = self.array(n.clone(), key, "an array of pole set names")?;
        if items.is_empty() {
            return Err(self.at(
                K::BadEmitOption,
                key,
                &n,
                "the selection is empty: name at least one pole set".to_string(),
            ));
        }
        let declared: Vec<&str> = sets.iter().map(|p| p.name.as_str()).collect();
        let what = if key == "emit.pole_sets" {
            "a pole set"
        } else {
            "a control pole set"
        };
        let mut chosen: Vec<String> = Vec::new();
        for (i, item) in items.iter().enumerate() {
            let key = format!("{key}[{i}]");
            let name = self.string(item, &key)?;
            if !declared.contains(&name.as_str()) {
                return Err(self.at(
                    K::BadEmitOption,
                    &key,
                    item,
                    format!(
                        "`{}` is not {what} of this spec (declared: {})",
                        name.escape_default(),
                        declared.join(", ")
                    ),
                ));
            }
            if chosen.contains(&name) {
                return Err(self.at(
                    K::BadEmitOption,
                    &key,
                    item,
                    format!("pole set `{name}` is selected twice"),
                ));
            }
            chosen.push(name);
        }
        // Spec order, whatever the order of the list.
        chosen.sort_by_key(|c| declared.iter().position(|d| d == c));
        Ok(chosen)
    }

    fn boolean(&self, n: &Node, key: &str) -> Res<bool> {
        match n.value {
            Value::Bool(b) => Ok(b),
            _ => Err(self.wrong_type(key, n, "a boolean")),
        }
    }

    /// The `[emit]` table.
    fn emit(
        &mut self,
        node: Node,
        pole_sets: &[PoleSet],
        control_poles: &[PoleSet],
        has_values: bool,
        synthesis: Synthesis,
    ) -> Res<EmitOptions> {
        let mut f = self.table(node, "emit", Some(EMIT_KEYS))?;
        let mut o = EmitOptions {
            selection: self.selection(&mut f, pole_sets, control_poles)?,
            ..EmitOptions::default()
        };
        if let Some(n) = f.take("estimator") {
            let form = self.string(&n, "emit.estimator")?;
            o.estimator = match form.as_str() {
                "predictor" => Estimator::Predictor,
                "current" => Estimator::Current,
                _ => {
                    return Err(self.at(
                        K::BadEmitOption,
                        "emit.estimator",
                        &n,
                        format!(
                            "estimator `{}` is not a form; the forms are \"predictor\" \
                             (x̂(k+1|k), the default) and \"current\" (x̂(k|k))",
                            form.escape_default()
                        ),
                    ))
                }
            };
            if o.estimator == Estimator::Current && synthesis != Synthesis::Observer {
                return Err(self.at(
                    K::SynthesisMismatch,
                    "emit.estimator",
                    &n,
                    "`estimator` chooses the form of an observer; a controller has none".into(),
                ));
            }
        }
        if let Some(n) = f.take("prefix") {
            o.prefix = Some(self.identifier(&n, "emit.prefix", IdentRole::SpecName, "prefix")?);
        }
        for (key, slot) in [("float64", &mut o.float64), ("float32", &mut o.float32)] {
            if let Some(n) = f.take(key) {
                let k = format!("emit.{key}");
                *slot = Some(self.identifier(&n, &k, IdentRole::SpecName, "type name")?);
            }
        }
        if let Some(n) = f.take("types_header") {
            let h = self.string(&n, "emit.types_header")?;
            let ok = h.ends_with(".h")
                && h.len() <= 255
                && !h.starts_with('/')
                && !h.split('/').any(|part| part == "..")
                && h.bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b"_-./".contains(&b));
            if !ok {
                return Err(self.at(
                    K::BadEmitOption,
                    "emit.types_header",
                    &n,
                    format!(
                        "`{}` is not a header name: letters, digits, `_-./`, relative, ending in `.h`",
                        h.escape_default()
                    ),
                ));
            }
            o.types_header = Some(h);
        }
        if let Some(n) = f.take("bound") {
            let method = self.string(&n, "emit.bound")?;
            o.bound = match method.as_str() {
                "a-priori" => super::ErrorBound::APriori,
                "running" => super::ErrorBound::Running,
                _ => {
                    return Err(self.at(
                        K::BadEmitOption,
                        "emit.bound",
                        &n,
                        format!(
                            "bound `{}` is not a method; the methods are \"a-priori\" (the \
                             default) and \"running\"",
                            method.escape_default()
                        ),
                    ))
                }
            };
        }
        if let Some(n) = f.take("values_header") {
            let on = self.boolean(&n, "emit.values_header")?;
            if on && !has_values {
                return Err(self.at(
                    K::BadEmitOption,
                    "emit.values_header",
                    &n,
                    "values_header = true, but the spec has no [values] to write".to_string(),
                ));
            }
            o.values_header = Some(on);
        }
        if let Some(n) = f.take("header_only") {
            o.header_only = match n.value {
                Value::Bool(b) => b,
                _ => return Err(self.wrong_type("emit.header_only", &n, "a boolean")),
            };
        }
        for (key, slot, max) in [
            ("guard_bits_f64", &mut o.guard_bits_f64, 52u32),
            ("guard_bits_f32", &mut o.guard_bits_f32, 23u32),
        ] {
            if let Some(n) = f.take(key) {
                let k = format!("emit.{key}");
                match n.value {
                    Value::Int(v) if (1..=i64::from(max)).contains(&v) => *slot = v as u32,
                    Value::Int(v) => {
                        return Err(self.at(
                            K::BadEmitOption,
                            &k,
                            &n,
                            format!(
                                "{v} is outside 1..={max} (the guard threshold 2^-bits must \
                                 stay above the type's precision)"
                            ),
                        ))
                    }
                    _ => return Err(self.wrong_type(&k, &n, "an integer")),
                }
            }
        }
        if let Some(n) = f.take("c_standard") {
            o.c_standard = match self.string(&n, "emit.c_standard")?.as_str() {
                "c99" => CStandard::C99,
                "c89" => CStandard::C89,
                other => {
                    return Err(self.at(
                        K::BadEmitOption,
                        "emit.c_standard",
                        &n,
                        format!(
                            "`{}` is not a supported C standard; expected \"c99\" or \"c89\"",
                            other.escape_default()
                        ),
                    ))
                }
            };
        }
        if let Some(n) = f.take("languages") {
            let items = self.array(n, "emit.languages", "an array of language names")?;
            let mut langs: Vec<Language> = Vec::new();
            for item in &items {
                let name = self.string(item, "emit.languages")?;
                let expected = Language::ALL
                    .map(|l| format!("\"{}\"", l.as_str()))
                    .join(", ");
                let Some(l) = Language::parse(&name) else {
                    return Err(self.at(
                        K::BadEmitOption,
                        "emit.languages",
                        item,
                        format!(
                            "`{}` is not a language `generate` writes; expected one of {expected}",
                            name.escape_default()
                        ),
                    ));
                };
                if langs.contains(&l) {
                    return Err(self.at(
                        K::BadEmitOption,
                        "emit.languages",
                        item,
                        format!("`{name}` is listed twice"),
                    ));
                }
                langs.push(l);
            }
            if langs.is_empty() {
                let line = self.key_lines.get("emit.languages").copied();
                return Err(self.err(
                    K::BadEmitOption,
                    "emit.languages",
                    line,
                    "the list is empty; name at least one language".to_string(),
                ));
            }
            langs.sort();
            o.languages = langs;
        }
        if let Some(n) = f.take("crate") {
            let name = self.string(&n, "emit.crate")?;
            let ok = name.len() <= 64
                && name.bytes().next().is_some_and(|b| b.is_ascii_alphabetic())
                && name
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
            if !ok {
                return Err(self.at(
                    K::BadEmitOption,
                    "emit.crate",
                    &n,
                    format!(
                        "`{}` is not a Cargo package name: a letter, then letters, digits, `_` \
                         or `-`, at most 64 characters",
                        name.escape_default()
                    ),
                ));
            }
            o.crate_name = Some(name);
        }
        if o.header_only && o.c_standard == CStandard::C89 {
            let line = self.key_lines.get("emit.header_only").copied();
            return Err(self.err(
                K::BadEmitOption,
                "emit.header_only",
                line,
                "header_only needs `static inline`, which C89 lacks; use c_standard = \"c99\""
                    .to_string(),
            ));
        }
        Ok(o)
    }

    fn values(&mut self, node: Node, parameters: &[String]) -> Res<Vec<(String, Rational)>> {
        self.named_constants(node, "values", parameters, K::NotAParameter, |k| {
            format!(
                "`{}` is not a parameter (declared: {})",
                k.escape_default(),
                parameters.join(", ")
            )
        })
    }

    /// A table of exact constants keyed by `names` (`[values]` by parameter,
    /// `[initial]` by state): each value a string (an exact constant) or a
    /// number, an unknown key `unknown` with the message `message(key)`.
    /// The entries come back in `names` order, those not given left out.
    pub(super) fn named_constants(
        &mut self,
        node: Node,
        table: &str,
        names: &[String],
        unknown: SpecErrorKind,
        message: impl Fn(&str) -> String,
    ) -> Res<Vec<(String, Rational)>> {
        let mut f = self.table(node, table, None)?;
        let mut given: Vec<(String, Rational)> = Vec::new();
        for (k, v) in std::mem::take(&mut f.entries) {
            let key = format!("{table}.{k}");
            if !names.contains(&k) {
                let line = self.key_lines.get(&key).copied();
                return Err(self.err(unknown, &key, line, message(&k)));
            }
            let q = match &v.value {
                Value::Str(s) => constant(s).map_err(|(kind, msg)| self.at(kind, &key, &v, msg))?,
                Value::Int(i) => Rational::from(*i),
                Value::Float(x) => self.float(*x, &v, &key)?,
                _ => {
                    return Err(self.wrong_type(
                        &key,
                        &v,
                        "a string (an exact constant) or a number",
                    ))
                }
            };
            given.push((k, q));
        }
        let mut out = Vec::with_capacity(given.len());
        for name in names {
            if let Some(i) = given.iter().position(|(k, _)| k == name) {
                out.push(given.swap_remove(i));
            }
        }
        Ok(out)
    }

    /// A TOML float, taken as the decimal written in the file.
    pub(super) fn float(&self, x: f64, node: &Node, key: &str) -> Res<Rational> {
        if !x.is_finite() {
            return Err(self.at(
                K::NonFinite,
                key,
                node,
                format!("{x} is not a finite number"),
            ));
        }
        // The source text is TOML float syntax (digits, `.`, `e`, sign, `_`),
        // which the expression parser reads exactly once the `_` are gone.
        let written = node
            .span
            .as_ref()
            .and_then(|s| self.source_slice(s))
            .map(|t| t.replace('_', ""))
            .and_then(|t| match Expr::parse(&t) {
                Ok(Expr::Num(ref q)) => Some(q.clone()),
                _ => None,
            });
        // Without a span, the exact binary value is still exact and finite.
        written.or_else(|| Rational::from_f64(x)).ok_or_else(|| {
            self.at(
                K::NonFinite,
                key,
                node,
                format!("{x} is not a finite number"),
            )
        })
    }

    fn source_slice(&self, span: &Range<usize>) -> Option<String> {
        self.text.get(span.clone()).map(str::to_string)
    }

    fn system(&mut self, node: Node, synthesis: Synthesis, params: &[String]) -> Res<System> {
        let mut f = self.table(node, "system", Some(SYSTEM_KEYS))?;
        let a_node = self.required(&mut f, "A", "the n×n state matrix")?;
        let a_line = self.key_lines.get("system.A").copied();
        let a = self.matrix(a_node, "system.A", params)?;
        let n = a.len();
        if n == 0 || a[0].is_empty() {
            return Err(self.err(
                K::EmptyMatrix,
                "system.A",
                a_line,
                "A has no entries".into(),
            ));
        }
        if a[0].len() != n {
            return Err(self.err(
                K::NotSquare,
                "system.A",
                a_line,
                format!("A must be square but is {n}×{}", a[0].len()),
            ));
        }

        let c_node = f.take("C");
        let b_node = f.take("B");
        let reference = f.take("reference");
        let (c, b) = match (synthesis, c_node, b_node) {
            (Synthesis::Observer, Some(c), b) => {
                let c = self.output_matrix(c, n, params)?;
                // Known inputs: see `inputs.rs`.
                let b = b.map(|b| self.known_inputs(b, n, params)).transpose()?;
                (Some(c), b)
            }
            (Synthesis::Controller, None, Some(b)) => {
                (None, Some(self.input_matrix(b, n, params)?))
            }
            (syn, c, _) => {
                let wrong = syn == Synthesis::Controller && c.is_some();
                let want = match syn {
                    Synthesis::Observer => "C",
                    Synthesis::Controller => "B",
                };
                let key = if wrong {
                    "system.C".to_string()
                } else {
                    "system".to_string()
                };
                let line = self.key_lines.get(&key).copied().or(f.line);
                let message = if wrong {
                    "a controller spec takes `B`, not `C` (set synthesis = \"observer\" for an observer; \
                     an observer may give `B` too, for its known inputs)"
                        .to_string()
                } else {
                    match syn {
                        Synthesis::Observer => "an observer spec needs `C` in [system] (what is \
                                                measured; `B` alone gives only its known inputs)"
                            .to_string(),
                        Synthesis::Controller => {
                            format!("{} spec needs `{want}` in [system]", article(syn))
                        }
                    }
                };
                return Err(self.err(K::SynthesisMismatch, &key, line, message));
            }
        };

        let continuous = match f.take("continuous") {
            None => false,
            Some(Node {
                value: Value::Bool(v),
                ..
            }) => v,
            Some(other) => return Err(self.wrong_type("system.continuous", &other, "a boolean")),
        };
        let disc_node = f.take("discretization");
        let step_node = f.take("step");
        if !continuous {
            if let Some((k, node)) = disc_node
                .map(|d| ("discretization", d))
                .or(step_node.map(|s| ("step", s)))
            {
                let key = format!("system.{k}");
                return Err(self.at(
                    K::DiscretizationWithoutContinuous,
                    &key,
                    &node,
                    format!("`{k}` applies only to a continuous-time model; add `continuous = true` or remove it"),
                ));
            }
            return Ok(System {
                a,
                c,
                b,
                discretization: None,
                reference,
            });
        }
        let Some(disc_node) = disc_node else {
            return Err(self.err(
                K::MissingKey,
                "system.discretization",
                self.key_lines.get("system.continuous").copied(),
                "`continuous = true` needs `discretization` (\"zoh\", \"tustin\" or \"euler\")"
                    .into(),
            ));
        };
        let method = self.string(&disc_node, "system.discretization")?;
        let method = match method.as_str() {
            "euler" => DiscretizationMethod::Euler,
            "zoh" => DiscretizationMethod::Zoh,
            "tustin" => DiscretizationMethod::Tustin,
            _ => {
                return Err(self.at(
                    K::UnsupportedDiscretization,
                    "system.discretization",
                    &disc_node,
                    format!(
                        "discretization `{}` is not supported; the methods are \"zoh\", \"tustin\" \
                         and \"euler\"",
                        method.escape_default()
                    ),
                ))
            }
        };
        let Some(step_node) = step_node else {
            return Err(self.err(
                K::MissingKey,
                "system.step",
                self.key_lines.get("system.continuous").copied(),
                "`continuous = true` needs `step`, the sampling period (an expression in the parameters)".into(),
            ));
        };
        let step = self.expr(&step_node, "system.step", Scope::Parameters(params), "step")?;
        if step.symbols().is_empty() {
            match step.eval_rational(&|_| None) {
                Ok(q) if q > 0 => {}
                Ok(q) => {
                    return Err(self.at(
                        K::NonPositiveStep,
                        "system.step",
                        &step_node,
                        format!("the step must be positive, not {q}"),
                    ))
                }
                Err(e) => {
                    return Err(self.at(
                        K::NonFinite,
                        "system.step",
                        &step_node,
                        format!("step: {e}"),
                    ))
                }
            }
        }
        let symbolic = match method {
            DiscretizationMethod::Euler => Ok(super::discretize::Symbolic::Exact(
                euler_a(&a, &step),
                b.as_ref().map(|b| scale(b, &step)),
            )),
            DiscretizationMethod::Zoh => super::discretize::zoh(params, &a, b.as_ref(), &step),
            DiscretizationMethod::Tustin => {
                super::discretize::tustin(params, &a, b.as_ref(), &step)
            }
        };
        let (a_d, b_d, no_closed_form, exponentials) = match symbolic {
            Ok(super::discretize::Symbolic::Exact(a_d, b_d)) => (a_d, b_d, None, Vec::new()),
            Ok(super::discretize::Symbolic::InExponentials {
                a: a_d,
                b: b_d,
                exponentials,
            }) => (a_d, b_d, None, exponentials),
            // The numeric commands compute the hold at the values from the
            // continuous matrices (`Spec::discrete_at`); the symbolic ones
            // refuse with this reason (`Spec::symbolic_refusal`).
            Ok(super::discretize::Symbolic::NoClosedForm(why)) => {
                (a.clone(), b.clone(), Some(why), Vec::new())
            }
            Err(why) => {
                return Err(self.at(
                    K::BadExpression,
                    "system.discretization",
                    &disc_node,
                    format!("the discretization could not be formed: {why}"),
                ))
            }
        };
        Ok(System {
            a: a_d,
            c,
            b: b_d,
            discretization: Some(Discretization {
                method,
                step,
                a_continuous: a,
                b_continuous: b,
                no_closed_form,
                exponentials,
            }),
            reference,
        })
    }

    /// C: m×n with 1 ≤ m ≤ n.
    fn output_matrix(&mut self, node: Node, n: usize, params: &[String]) -> Res<Vec<Vec<Expr>>> {
        let c = self.matrix(node, "system.C", params)?;
        let line = self.key_lines.get("system.C").copied();
        let m = c.len();
        if m == 0 {
            return Err(self.err(
                K::BadOutputCount,
                "system.C",
                line,
                "C has no rows: an observer needs at least one output".into(),
            ));
        }
        if c[0].len() != n {
            return Err(self.err(
                K::DimensionMismatch,
                "system.C",
                line,
                format!(
                    "C has {} columns but A is {n}×{n}: C must be m×{n}",
                    c[0].len()
                ),
            ));
        }
        if m > n {
            return Err(self.err(
                K::BadOutputCount,
                "system.C",
                line,
                format!("C has {m} rows, more outputs than the {n} states (m ≤ n is required)"),
            ));
        }
        Ok(c)
    }

    /// B: n×m with 1 ≤ m ≤ n.
    fn input_matrix(&mut self, node: Node, n: usize, params: &[String]) -> Res<Vec<Vec<Expr>>> {
        let b = self.matrix(node, "system.B", params)?;
        let line = self.key_lines.get("system.B").copied();
        if b.len() != n {
            return Err(self.err(
                K::DimensionMismatch,
                "system.B",
                line,
                format!("B has {} rows but A is {n}×{n}: B must be {n}×m", b.len()),
            ));
        }
        let m = b[0].len();
        if m == 0 {
            return Err(self.err(
                K::BadOutputCount,
                "system.B",
                line,
                "B has no columns: a controller needs at least one input".into(),
            ));
        }
        if m > n {
            return Err(self.err(
                K::BadOutputCount,
                "system.B",
                line,
                format!("B has {m} columns, more inputs than the {n} states (m ≤ n is required)"),
            ));
        }
        Ok(b)
    }

    /// `[[control_poles]]` of an observer spec with known inputs: pole sets
    /// for the state feedback u = K x̂ through the spec's `B`, read as
    /// `[[poles]]` are for a controller.
    fn control_poles(
        &mut self,
        node: Node,
        spec_name: &str,
        params: &[String],
        a: &[Vec<Expr>],
        model: &Model,
    ) -> Res<Vec<PoleSet>> {
        let line = self.key_lines.get("control_poles").copied();
        let b = match model {
            Model::Observer {
                inputs: Some(inputs),
                ..
            } => &inputs.b,
            Model::Observer { inputs: None, .. } => {
                return Err(self.err(
                    K::MissingKey,
                    "control_poles",
                    line,
                    "[[control_poles]] place eig(A + B K) through the known inputs: the \
                     spec needs `B` in [system]"
                        .into(),
                ))
            }
            Model::Controller { .. } => {
                return Err(self.err(
                    K::PoleSetForm,
                    "control_poles",
                    line,
                    "a controller spec's [[poles]] are already its control poles; \
                     [[control_poles]] go with synthesis = \"observer\" and `B`"
                        .into(),
                ))
            }
        };
        let n = a.len();
        self.pole_sets(
            node,
            PoleTable::Control,
            spec_name,
            params,
            n,
            (a, b, Synthesis::Controller),
        )
    }

    fn pole_sets(
        &mut self,
        node: Node,
        table: PoleTable,
        spec_name: &str,
        params: &[String],
        n: usize,
        model: (&[Vec<Expr>], &[Vec<Expr>], Synthesis),
    ) -> Res<Vec<PoleSet>> {
        // Outputs of an observer (rows of C), inputs of a controller
        // (columns of B).
        let m = match model.2 {
            Synthesis::Observer => model.1.len(),
            Synthesis::Controller => model.1.first().map_or(0, Vec::len),
        };
        let tkey = table.key();
        let poles_line = self.key_lines.get(tkey).copied();
        let items = self.array(node, tkey, &format!("an array of tables ([[{tkey}]])"))?;
        if items.is_empty() {
            return Err(self.err(
                K::MissingKey,
                tkey,
                poles_line,
                format!("no pole sets: give at least one [[{tkey}]] table"),
            ));
        }
        let mut sets: Vec<PoleSet> = Vec::with_capacity(items.len());
        for (i, item) in items.into_iter().enumerate() {
            let path = format!("{tkey}[{i}]");
            let mut f = self.table(item, &path, Some(POLE_KEYS))?;
            let line = f.line.or(poles_line).unwrap_or(1);
            if let Some(d) = f.take("description") {
                self.string(&d, &f.key("description"))?;
            }
            let name_key = f.key("name");
            let name_node = self.required(&mut f, "name", "the pole set's name")?;
            let name =
                self.identifier(&name_node, &name_key, IdentRole::PoleSet, "pole set name")?;
            let func = format!("{spec_name}_{}{name}_f32", table.function_prefix());
            if func.len() > ident::MAX_IDENT_LEN {
                return Err(self.at(
                    K::InvalidIdentifier,
                    &name_key,
                    &name_node,
                    format!(
                        "the generated function `{func}` would be {} characters long (at most {})",
                        func.len(),
                        ident::MAX_IDENT_LEN
                    ),
                ));
            }
            if let Some(prev) = sets.iter().find(|s| s.name == name) {
                return Err(self.at(
                    K::DuplicatePoleSet,
                    &name_key,
                    &name_node,
                    format!(
                        "a pole set named `{name}` already exists (line {})",
                        prev.line
                    ),
                ));
            }
            let forms: Vec<(&str, Node)> = ["values", "symbols", "coefficients", "assign"]
                .into_iter()
                .filter_map(|k| f.take(k).map(|v| (k, v)))
                .collect();
            let mut forms = forms.into_iter();
            let (form, node) = match (forms.next(), forms.next()) {
                (Some(one), None) => one,
                (None, _) => {
                    return Err(self.err(
                        K::PoleSetForm,
                        &path,
                        Some(line),
                        format!("pole set `{name}` gives no poles: give one of `values`, `symbols`, `coefficients`, `assign`"),
                    ))
                }
                (Some((a, _)), Some((b, bnode))) => {
                    let key = f.key(b);
                    return Err(self.at(
                        K::PoleSetForm,
                        &key,
                        &bnode,
                        format!("pole set `{name}` gives both `{a}` and `{b}`: give exactly one"),
                    ));
                }
            };
            let key = f.key(form);
            let written = (form == "values").then(|| written_poles(&node));
            let poles = match form {
                "values" => PoleSpec::Values(self.pole_values(node, &key, params, n)?),
                "assign" => {
                    PoleSpec::Values(self.assign(node, &key, params, n, model.0, model.1, model.2)?)
                }
                "symbols" => {
                    let list_line = self.key_lines.get(&key).copied();
                    let syms = self.names(node, &key, IdentRole::Argument, "pole symbol")?;
                    if let Some((j, s)) = syms.iter().enumerate().find(|(_, s)| params.contains(s))
                    {
                        let k = format!("{key}[{j}]");
                        let l = self.key_lines.get(&k).copied().or(list_line);
                        return Err(self.err(
                            K::SymbolCollision,
                            &k,
                            l,
                            format!("pole symbol `{s}` is also a parameter; generated functions take both as arguments"),
                        ));
                    }
                    self.count_poles(syms.len(), n, &key, list_line, "symbols")?;
                    PoleSpec::Symbols(syms)
                }
                _ => {
                    // Run-time symbols the coefficients may use: they become
                    // trailing function arguments, like pole symbols.
                    let arguments = match f.take("arguments") {
                        Some(anode) => {
                            let akey = f.key("arguments");
                            let alist = self.key_lines.get(&akey).copied();
                            let args = self.names(anode, &akey, IdentRole::Argument, "argument")?;
                            if let Some((j, a)) =
                                args.iter().enumerate().find(|(_, a)| params.contains(a))
                            {
                                let k = format!("{akey}[{j}]");
                                let l = self.key_lines.get(&k).copied().or(alist);
                                return Err(self.err(
                                    K::SymbolCollision,
                                    &k,
                                    l,
                                    format!("argument `{a}` is also a parameter; generated functions take both as arguments"),
                                ));
                            }
                            args
                        }
                        None => Vec::new(),
                    };
                    let scope_names: Vec<String> =
                        params.iter().chain(arguments.iter()).cloned().collect();
                    let list_line = self.key_lines.get(&key).copied();
                    let items = self.array(node, &key, "an array of strings")?;
                    let mut cs = Vec::with_capacity(items.len());
                    for (j, it) in items.iter().enumerate() {
                        let k = format!("{key}[{j}]");
                        self.record(&k, self.line(&it.span));
                        cs.push(self.expr(
                            it,
                            &k,
                            Scope::Parameters(&scope_names),
                            &format!("coefficient c{j}"),
                        )?);
                    }
                    self.count_poles(cs.len(), n, &key, list_line, "coefficients")?;
                    PoleSpec::Coefficients {
                        coefficients: cs,
                        arguments,
                    }
                }
            };
            if form != "coefficients" {
                if let Some(anode) = f.take("arguments") {
                    let akey = f.key("arguments");
                    return Err(self.at(
                        K::PoleSetForm,
                        &akey,
                        &anode,
                        format!("pole set `{name}`: `arguments` goes with `coefficients` only"),
                    ));
                }
            }
            let allow_unstable = match f.take("allow_unstable") {
                None => false,
                Some(Node {
                    value: Value::Bool(b),
                    ..
                }) => b,
                Some(other) => {
                    return Err(self.wrong_type(&f.key("allow_unstable"), &other, "a boolean"))
                }
            };
            let robust = self.robust_key(&mut f, &name, &poles, m)?;
            sets.push(PoleSet {
                name,
                poles,
                line,
                allow_unstable,
                robust,
                written,
            });
        }
        Ok(sets)
    }

    /// `robust = true` (docs/spec-reference.md): a choice among the gains
    /// that place the poles, so only where there is one — several outputs
    /// (inputs) and explicit `values`.
    fn robust_key(&self, f: &mut Fields, name: &str, poles: &PoleSpec, m: usize) -> Res<bool> {
        let key = f.key("robust");
        let node = match f.take("robust") {
            None => return Ok(false),
            Some(node) => node,
        };
        let Value::Bool(robust) = node.value else {
            return Err(self.wrong_type(&key, &node, "a boolean"));
        };
        if !robust {
            return Ok(false);
        }
        let why = if m == 1 {
            Some(
                "with one output (input) the gain that places a pole set is unique, so there \
                 is no choice to make robust; remove `robust = true`"
                    .to_string(),
            )
        } else if !matches!(poles, PoleSpec::Values(_)) {
            Some(
                "the robust choice is made at explicit poles: give them as `values` \
                 (run-time `symbols` and `coefficients` fix no eigenvectors to choose)"
                    .to_string(),
            )
        } else {
            None
        };
        match why {
            Some(why) => Err(self.at(
                K::RobustWithoutChoice,
                &key,
                &node,
                format!("pole set `{name}`: {why}"),
            )),
            None => Ok(true),
        }
    }

    fn count_poles(
        &self,
        got: usize,
        n: usize,
        key: &str,
        line: Option<usize>,
        what: &str,
    ) -> Res<()> {
        if got == n {
            return Ok(());
        }
        let message = match what {
            "coefficients" => format!(
                "{got} coefficients given; need exactly n = {n} (c0 … c{} of the monic characteristic polynomial)",
                n.saturating_sub(1)
            ),
            "values" => format!("{got} poles given (a complex pair counts 2); the system has n = {n}"),
            _ => format!("{got} pole symbols given; the system has n = {n}"),
        };
        Err(self.err(K::WrongPoleCount, key, line, message))
    }

    fn pole_values(
        &mut self,
        node: Node,
        key: &str,
        params: &[String],
        n: usize,
    ) -> Res<Vec<PoleValue>> {
        let list_line = self.key_lines.get(key).copied();
        let items = self.array(node, key, "an array of poles")?;
        let mut out = Vec::with_capacity(items.len());
        for (j, item) in items.into_iter().enumerate() {
            let k = format!("{key}[{j}]");
            self.record(&k, self.line(&item.span));
            let scope = Scope::PoleValues(params);
            match &item.value {
                Value::Str(text) => {
                    let pole = self.expr(&item, &k, scope, "pole").map_err(|mut e| {
                        if let Some(hint) = complex_pole_hint(text) {
                            e.message.push_str(&hint);
                        }
                        e
                    })?;
                    out.push(PoleValue::Real(pole));
                }
                Value::Array(pair) if pair.len() == 2 => {
                    let re = self.expr(&pair[0], &format!("{k}[0]"), scope, "real part")?;
                    let im = self.expr(&pair[1], &format!("{k}[1]"), scope, "imaginary part")?;
                    if im.symbols().is_empty() && matches!(im.eval_rational(&|_| None), Ok(q) if q == 0) {
                        return Err(self.at(
                            K::ZeroImaginaryPart,
                            &format!("{k}[1]"),
                            &pair[1],
                            "the imaginary part of a complex pair is zero; give two real poles instead".into(),
                        ));
                    }
                    out.push(PoleValue::Complex { re, im });
                }
                Value::Array(pair) => {
                    return Err(self.at(
                        K::WrongType,
                        &k,
                        &item,
                        format!("a complex pole pair is a two-element array [\"re\", \"im\"], not {} elements", pair.len()),
                    ))
                }
                _ => return Err(self.wrong_type(&k, &item, "a string (a real pole) or an array [\"re\", \"im\"]")),
            }
        }
        let count: usize = out.iter().map(PoleValue::count).sum();
        self.count_poles(count, n, key, list_line, "values")?;
        Ok(out)
    }
}

/// The hint for a pole written as a complex number in one string
/// (`"0.5+0.2i"`, `"0.5 - 0.2j"`, `"0.2i"`), which the expression syntax has
/// no `i` for: the pair as the two-element array it must be, `["0.5",
/// "0.2"]` (re ± i·im, so the sign of the imaginary part does not matter).
/// `None` when the text does not end in `i` or `j` after a number.
fn complex_pole_hint(text: &str) -> Option<String> {
    let body = text.trim().strip_suffix(['i', 'j'])?.trim_end();
    let bytes = body.as_bytes();
    // The last sign that is not an exponent's: where the imaginary part starts.
    let split = (1..bytes.len())
        .rev()
        .find(|&k| matches!(bytes[k], b'+' | b'-') && !matches!(bytes[k - 1], b'e' | b'E'))
        .unwrap_or(0);
    let (re, im) = body.split_at(split);
    let re = if re.trim().is_empty() { "0" } else { re.trim() };
    let im = im.trim().trim_start_matches(['+', '-']).trim();
    let im = im.strip_suffix('*').map_or(im, str::trim_end);
    let im = if im.is_empty() { "1" } else { im };
    let number = |s: &str| {
        !s.is_empty()
            && s.bytes()
                .all(|b| b.is_ascii_digit() || b"./eE+-".contains(&b))
            && s.bytes().any(|b| b.is_ascii_digit())
    };
    (number(re) && number(im)).then(|| {
        format!(
            "; a complex pole is written as the pair [\"re\", \"im\"] (re ± i·im): \
             [\"{re}\", \"{im}\"]"
        )
    })
}

/// A `values = [...]` list as the file writes it: each string quoted as
/// given, a pair as `["re", "im"]` (the loader has checked the shapes
/// before anything reads this).
fn written_poles(node: &Node) -> String {
    fn item(n: &Node) -> String {
        match &n.value {
            Value::Str(s) => format!("{s:?}"),
            Value::Array(a) => format!("[{}]", a.iter().map(item).collect::<Vec<_>>().join(", ")),
            _ => String::new(),
        }
    }
    item(node)
}

/// The two tables of pole sets: the spec's gains (`[[poles]]`) and an
/// observer's state feedback (`[[control_poles]]`).
#[derive(Clone, Copy, PartialEq, Eq)]
enum PoleTable {
    Poles,
    Control,
}

impl PoleTable {
    fn key(self) -> &'static str {
        match self {
            PoleTable::Poles => "poles",
            PoleTable::Control => "control_poles",
        }
    }

    /// What the generated functions' names put before the set's name.
    fn function_prefix(self) -> &'static str {
        match self {
            PoleTable::Poles => "",
            PoleTable::Control => CONTROL_PREFIX,
        }
    }
}

fn article(syn: Synthesis) -> &'static str {
    match syn {
        Synthesis::Observer => "an observer",
        Synthesis::Controller => "a controller",
    }
}

struct System {
    a: Vec<Vec<Expr>>,
    c: Option<Vec<Vec<Expr>>>,
    b: Option<Vec<Vec<Expr>>>,
    discretization: Option<Discretization>,
    /// `reference`, checked once the control poles are known.
    reference: Option<Node>,
}

fn is_zero(e: &Expr) -> bool {
    matches!(e, Expr::Num(q) if *q == 0)
}

/// `step·M`, entrywise; exact zeros stay `0` to keep the trees small.
fn scale(m: &[Vec<Expr>], step: &Expr) -> Vec<Vec<Expr>> {
    m.iter()
        .map(|row| {
            row.iter()
                .map(|e| {
                    if is_zero(e) {
                        Expr::num(0)
                    } else {
                        Expr::Mul(Box::new(step.clone()), Box::new(e.clone()))
                    }
                })
                .collect()
        })
        .collect()
}

/// Euler: A_d = I + step·A.
fn euler_a(a: &[Vec<Expr>], step: &Expr) -> Vec<Vec<Expr>> {
    let mut ad = scale(a, step);
    for (i, row) in ad.iter_mut().enumerate() {
        if let Some(e) = row.get_mut(i) {
            let s = std::mem::replace(e, Expr::num(0));
            *e = if is_zero(&s) {
                Expr::num(1)
            } else {
                Expr::Add(Box::new(Expr::num(1)), Box::new(s))
            };
        }
    }
    ad
}

/// Parses an expression within the limits that make later exact evaluation
/// and dropping of the tree safe; errors are (kind, message).
fn parse_bounded(text: &str) -> Result<Expr, (SpecErrorKind, String)> {
    let shown = shorten(text);
    let ops = text.bytes().filter(|b| b"+-*/^()".contains(b)).count();
    if ops > MAX_EXPR_OPERATORS {
        return Err((
            K::BadExpression,
            format!(
                "expression has {ops} operators and parentheses (at most {MAX_EXPR_OPERATORS})"
            ),
        ));
    }
    let e = Expr::parse(text).map_err(|e| {
        // A Python/Fortran habit: say what to write instead.
        let hint = if text.contains("**") {
            format!(
                "; powers are written ^ (`{}`)",
                shorten(&text.replace("**", "^"))
            )
        } else {
            String::new()
        };
        (
            K::BadExpression,
            format!("cannot parse `{shown}`: {e}{hint}"),
        )
    })?;
    let depth = e.depth();
    if depth > MAX_EXPR_DEPTH {
        return Err((
            K::BadExpression,
            format!("expression `{shown}` nests {depth} levels deep (at most {MAX_EXPR_DEPTH})"),
        ));
    }
    let (degree, bits) = cost(&e);
    if degree > MAX_EXPR_DEGREE {
        return Err((
            K::BadExpression,
            format!("expression `{shown}` has degree up to {degree} (at most {MAX_EXPR_DEGREE})"),
        ));
    }
    if bits > MAX_CONSTANT_BITS {
        return Err((
            K::BadExpression,
            format!("the constants of `{shown}` grow to about {bits} bits (at most {MAX_CONSTANT_BITS})"),
        ));
    }
    Ok(e)
}

/// An exact constant in the expression syntax ([values], `--set`).
pub(super) fn constant(text: &str) -> Result<Rational, (SpecErrorKind, String)> {
    let shown = shorten(text);
    let t = text
        .trim()
        .trim_start_matches(['+', '-'])
        .to_ascii_lowercase();
    if matches!(t.as_str(), "inf" | "infinity" | "nan") {
        return Err((K::NonFinite, format!("`{shown}` is not a finite number")));
    }
    let e = parse_bounded(text)?;
    if let Some(s) = e.symbols().first() {
        let kind = if matches!(s.to_ascii_lowercase().as_str(), "inf" | "infinity" | "nan") {
            K::NonFinite
        } else {
            K::NonConstant
        };
        return Err((
            kind,
            format!("`{shown}` mentions `{s}`; a value must be a constant number"),
        ));
    }
    e.eval_rational(&|_| None).map_err(|err| match err {
        EvalError::DivisionByZero => (K::NonFinite, format!("`{shown}` divides by zero")),
        EvalError::UnknownSymbol(s) => (K::NonConstant, format!("`{shown}` mentions `{s}`")),
        EvalError::TooLarge { .. } => (K::BadExpression, format!("`{shown}`: {err}")),
    })
}

/// The text of an expression for a one-line message.
fn shorten(text: &str) -> String {
    let one_line: String = text.split_whitespace().collect::<Vec<_>>().join(" ");
    match one_line.char_indices().nth(60) {
        Some((i, _)) => format!("{}…", &one_line[..i]),
        None => one_line,
    }
}

/// Upper bounds on (degree in the symbols, bits of the constants) reached
/// while evaluating `e`. Recursive: called only after the depth check.
fn cost(e: &Expr) -> (u64, u64) {
    (degree_bound(e), e.value_bits_bound(&|_| 0))
}

/// An upper bound on the total degree of `e` in its symbols, counting
/// through powers (`(h^10)^10` has degree 100).
fn degree_bound(e: &Expr) -> u64 {
    match e {
        Expr::Num(_) => 0,
        Expr::Sym(_) => 1,
        Expr::Neg(a) => degree_bound(a),
        Expr::Pow(a, k) => degree_bound(a).saturating_mul(u64::from(k.unsigned_abs())),
        Expr::Add(a, b) | Expr::Sub(a, b) => degree_bound(a).max(degree_bound(b)),
        Expr::Mul(a, b) | Expr::Div(a, b) => degree_bound(a).saturating_add(degree_bound(b)),
    }
}

pub(super) fn numeric_values(spec: &Spec, overrides: &[(String, String)]) -> Res<Vec<Rational>> {
    let err = |kind, key: String, line, message| SpecError {
        file: spec.path.clone(),
        line,
        key,
        message,
        kind,
    };
    let mut vals: Vec<Option<Rational>> = spec
        .parameters
        .iter()
        .map(|p| {
            spec.values
                .iter()
                .find(|(k, _)| k == p)
                .map(|(_, q)| q.clone())
        })
        .collect();
    let exponentials: &[super::ExponentialArgument] = spec
        .discretization
        .as_ref()
        .map_or(&[], |d| d.exponentials.as_slice());
    for (name, text) in overrides {
        let key = format!("--set {name}");
        if exponentials.iter().any(|e| &e.name == name) {
            return Err(err(
                K::NotAParameter,
                key,
                None,
                format!(
                    "`{name}` is the exponential argument e^{{λ h}} of the zero-order hold, \
                     computed from the parameters' values; set the parameters instead"
                ),
            ));
        }
        let Some(i) = spec.parameters.iter().position(|p| p == name) else {
            return Err(err(
                K::NotAParameter,
                key,
                None,
                format!(
                    "`{}` is not a parameter (declared: {})",
                    name.escape_default(),
                    spec.parameters.join(", ")
                ),
            ));
        };
        vals[i] = Some(constant(text).map_err(|(kind, msg)| err(kind, key, None, msg))?);
    }
    let mut out = Vec::with_capacity(vals.len());
    let given = spec.parameters.len() - exponentials.len();
    for (p, v) in spec.parameters[..given].iter().zip(vals) {
        match v {
            Some(q) => out.push(q),
            None => {
                return Err(err(
                    K::MissingValue,
                    "values".into(),
                    spec.line_of("parameters"),
                    format!(
                        "parameter `{p}` has no value: give it in [values] or with --set {p}=VALUE"
                    ),
                ))
            }
        }
    }
    if let Some(d) = &spec.discretization {
        let named: Vec<(String, Rational)> = spec.parameters[..given]
            .iter()
            .cloned()
            .zip(out.iter().cloned())
            .collect();
        for e in &d.exponentials {
            let v = exponential_at(d, e, &named).map_err(|message| {
                err(
                    K::NonFinite,
                    "system.discretization".into(),
                    spec.line_of("system.discretization"),
                    message,
                )
            })?;
            out.push(v);
        }
    }
    Ok(out)
}

/// `e^{λ h}` at exact parameter values, within 2^-[`ZOH_BITS`] (the
/// accuracy of the numeric hold), as an exact dyadic rational.
///
/// [`ZOH_BITS`]: super::ZOH_BITS
fn exponential_at(
    d: &super::Discretization,
    e: &super::ExponentialArgument,
    values: &[(String, Rational)],
) -> Result<Rational, String> {
    let at = |x: &Expr| {
        super::eval_entry(x, values).map_err(|why| {
            format!(
                "`{}` = {}: `{x}` at the values: {why}",
                e.name,
                d.definition(e)
            )
        })
    };
    let lambda_h = at(&e.eigenvalue)? * at(&d.step)?;
    crate::linalg::expm::expm(&vec![vec![lambda_h]], super::ZOH_BITS)
        .map(|x| x.value[0][0].clone())
        .map_err(|why| format!("`{}` = {} at the values: {why}", e.name, d.definition(e)))
}
