//! Code generation: a [`dae::Dae`] rendered through the minijinja templates
//! of one target (`templates/<target>/`: a `target.toml` and `.jinja`
//! files) into source files for another ecosystem (CasADi, SymPy, JAX,
//! Base Modelica, …).
//!
//! Input: a DAE (and optionally its flat model, for attributes such as
//! units). Output: [`OutputFile`]s (name and text) or diagnostics (`EC…`).
//! The context the templates see is built by [`context::build`] and
//! documented, with its version, in `templates/CONTEXT.md`; expressions
//! are printed by the filters of [`expr`].
//!
//! Invariants:
//! - No IO: the built-in templates are embedded at compile time (see
//!   `build.rs`); others arrive as text through [`TargetSet::from_files`].
//! - The DAE is read, never changed.
//! - A target that cannot express a feature the model uses refuses with a
//!   diagnostic naming the feature and its span (`EC001`, `EC002`), and an
//!   expression without a translation is `EC003`: never wrong code.
//! - This crate is the only home of minijinja (STYLE.md).

pub mod context;
pub mod expr;
pub mod function;
pub mod function_py;
pub mod onnx;

use causa_base::{Diagnostic, Span, codes};
use causa_ir::{dae, flat};
use context::Feature;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/templates.rs"));
}

/// `target.toml`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub name: String,
    pub description: String,
    /// The IR the target reads (`dae` is the only one so far).
    pub ir: String,
    /// The language of the output (`python`, `modelica`, …), informative.
    #[serde(default)]
    pub language: Option<String>,
    /// Model features the target can express (see [`Feature::key`]).
    #[serde(default)]
    pub features: Vec<String>,
    pub outputs: Vec<OutputSpec>,
    /// Free-form options passed to the templates as `target.options`.
    #[serde(default)]
    pub options: BTreeMap<String, toml::Value>,
}

/// One generated file: `file` with `{model}` replaced by the model's name
/// with dots as underscores, rendered from `template` (in the target's
/// folder).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    pub file: String,
    pub template: String,
}

/// What the templates see of their target (`target` in the context).
#[derive(Clone, Debug, Serialize)]
pub struct TargetInfo {
    pub name: String,
    pub description: String,
    pub features: Vec<String>,
    pub options: BTreeMap<String, toml::Value>,
}

/// A rendered file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputFile {
    pub name: String,
    pub text: String,
}

/// A set of targets with their template sources.
pub struct TargetSet {
    targets: Vec<TargetSpec>,
    /// Template name (`<target>/<file>`) → source.
    sources: BTreeMap<String, String>,
    /// Other files of the targets' folders (`<target>/<path>`, e.g. a
    /// vendored script), read by templates through `asset(path)`.
    assets: BTreeMap<String, String>,
}

impl TargetSet {
    /// The targets under `templates/`, embedded in the binary.
    pub fn builtin() -> TargetSet {
        TargetSet::from_files(
            embedded::FILES
                .iter()
                .map(|(p, t)| ((*p).to_owned(), (*t).to_owned())),
        )
        .unwrap_or_else(|e| panic!("the embedded templates are invalid: {e}"))
    }

    /// Targets from `(path under the templates folder, text)` pairs: every
    /// `<target>/target.toml` makes a target.
    pub fn from_files(
        files: impl IntoIterator<Item = (String, String)>,
    ) -> Result<TargetSet, String> {
        let mut targets = Vec::new();
        let mut sources = BTreeMap::new();
        let mut assets = BTreeMap::new();
        for (path, text) in files {
            if let Some(dir) = path.strip_suffix("/target.toml") {
                let spec: TargetSpec = toml::from_str(&text).map_err(|e| format!("{path}: {e}"))?;
                if spec.name != dir {
                    return Err(format!(
                        "{path}: name `{}` differs from its folder",
                        spec.name
                    ));
                }
                for f in &spec.features {
                    if !Feature::ALL.iter().any(|k| k.key() == f) {
                        return Err(format!("{path}: unknown feature `{f}`"));
                    }
                }
                targets.push(spec);
            } else if path.ends_with(".jinja") {
                sources.insert(path, text);
            } else {
                assets.insert(path, text);
            }
        }
        targets.sort_by(|a, b| a.name.cmp(&b.name));
        for t in &targets {
            for o in &t.outputs {
                let name = format!("{}/{}", t.name, o.template);
                if !sources.contains_key(&name) {
                    return Err(format!("{}: no template `{}`", t.name, o.template));
                }
            }
        }
        Ok(TargetSet {
            targets,
            sources,
            assets,
        })
    }

    pub fn targets(&self) -> &[TargetSpec] {
        &self.targets
    }

    pub fn try_target(&self, name: &str) -> Option<&TargetSpec> {
        self.targets.iter().find(|t| t.name == name)
    }

    /// Renders `target` for `dae`.
    pub fn generate(
        &self,
        target: &TargetSpec,
        dae: &dae::Dae,
        flat: Option<&flat::Model>,
    ) -> Result<Vec<OutputFile>, Vec<Diagnostic>> {
        let info = TargetInfo {
            name: target.name.clone(),
            description: target.description.clone(),
            features: target.features.clone(),
            options: target.options.clone(),
        };
        refuse_unsupported(target, dae, &context::feature_uses(dae))?;
        let built = context::build(dae, flat, info).map_err(|u| {
            vec![Diagnostic::error(
                codes::EC003,
                format!("target `{}` cannot translate {}", target.name, u.what),
                u.span,
            )]
        })?;
        let mut env = self
            .environment()
            .map_err(|e| vec![template_error(target, &e, dae.span)])?;
        // The onnx filter reads the table objects' data (a lookup's
        // segments and coefficients become constants of the graph).
        let tables = std::sync::Arc::new(built.context.tables.clone());
        let functions = std::sync::Arc::new(built.context.functions.clone());
        // What the graph cannot express (a function too large to inline,
        // one calling itself) is a refusal of the target (EC001), not a
        // template error.
        let refused = std::sync::Arc::new(std::sync::Mutex::new(None::<String>));
        let note = refused.clone();
        env.add_filter(
            "onnx",
            move |v: minijinja::Value,
                  out: String,
                  prefix: Option<String>,
                  names: Option<Vec<String>>| {
                onnx_filter(
                    &v,
                    &out,
                    prefix.as_deref(),
                    names.as_deref(),
                    &tables,
                    &functions,
                )
                .map_err(|(what, e)| {
                    if let (false, Ok(mut n)) = (what.starts_with("not an expression"), note.lock())
                    {
                        n.get_or_insert(what);
                    }
                    e
                })
            },
        );
        let ctx = minijinja::Value::from(minijinja::value::Serde(&built.context));
        let mut out = Vec::new();
        for o in &target.outputs {
            let name = format!("{}/{}", target.name, o.template);
            let text = env
                .get_template(&name)
                .and_then(|t| t.render(&ctx))
                .map_err(|e| {
                    let what = refused.lock().ok().and_then(|mut r| r.take());
                    vec![match what {
                        Some(what) => Diagnostic::error(
                            codes::EC001,
                            format!("target `{}` cannot express {what}", target.name),
                            dae.span,
                        ),
                        None => template_error(target, &e, dae.span),
                    }]
                })?;
            out.push(OutputFile {
                name: o.file.replace("{model}", &built.context.model.ident),
                text,
            });
        }
        Ok(out)
    }

    fn environment(&self) -> Result<minijinja::Environment<'_>, minijinja::Error> {
        let mut env = minijinja::Environment::new();
        env.set_syntax(
            minijinja::syntax::SyntaxConfig::builder()
                .keep_trailing_newline(true)
                .trim_blocks(true)
                .lstrip_blocks(true)
                .build()?,
        );
        env.set_undefined_behavior(minijinja::UndefinedBehavior::Strict);
        env.set_auto_escape_callback(|_| minijinja::AutoEscape::None);
        for (name, src) in &self.sources {
            env.add_template(name, src)?;
        }
        for &(filter, dialect) in expr::Dialect::ALL {
            env.add_filter(filter, move |v: minijinja::Value| print_filter(&v, dialect));
        }
        env.add_filter("pystr", |s: String| py_string(&s));
        // Text for a line comment: every run of whitespace, line breaks
        // included, one space (a description of several lines).
        env.add_filter("oneline", |s: String| {
            s.split_whitespace().collect::<Vec<_>>().join(" ")
        });
        env.add_filter("mquote", |s: String| flat::quote(&s));
        env.add_filter("pyfloat", |v: minijinja::Value| py_float(&v));
        env.add_filter("onnxstr", |s: String| onnx::quote(&s));
        env.add_filter("inline_script", |s: String| inline_in_html(&s));
        let assets = self.assets.clone();
        env.add_function("asset", move |path: String| {
            assets.get(&path).cloned().ok_or_else(|| {
                minijinja::Error::new(
                    minijinja::ErrorKind::TemplateNotFound,
                    format!("no asset `{path}` (a file under templates/)"),
                )
            })
        });
        Ok(env)
    }
}

fn print_filter(v: &minijinja::Value, dialect: expr::Dialect) -> Result<String, minijinja::Error> {
    if let Some(e) = v.downcast_object_ref::<context::ExprObject>() {
        return Ok(expr::print(&e.0, dialect));
    }
    if let Some(b) = v.downcast_object_ref::<function::FunctionBody>() {
        // A compiled function's body (1.7): JavaScript, C or Modelica.
        let printed = match dialect {
            expr::Dialect::Js => function::js(b),
            expr::Dialect::C => function::c(b),
            expr::Dialect::Modelica => function::modelica(b),
            expr::Dialect::Casadi => function_py::python(b, function_py::Flavor::Casadi),
            expr::Dialect::Sympy => function_py::python(b, function_py::Flavor::Sympy),
            expr::Dialect::Jax => function_py::python(b, function_py::Flavor::Jax),
            _ => Err(format!(
                "the body of `{}` prints in the js, c, modelica, casadi, sympy and jnp dialects only",
                b.name
            )),
        };
        return printed
            .map_err(|what| minijinja::Error::new(minijinja::ErrorKind::InvalidOperation, what));
    }
    if let Some(n) = v.as_i64() {
        return Ok(expr::print(
            &expr::Expr::Number { value: n as f64 },
            dialect,
        ));
    }
    if let Ok(x) = f64::try_from(v.clone()) {
        return Ok(expr::print(&expr::Expr::Number { value: x }, dialect));
    }
    Err(minijinja::Error::new(
        minijinja::ErrorKind::InvalidOperation,
        format!("not an expression: {v}"),
    ))
}

/// `{{ e | onnx(name) }}`: the ONNX nodes computing `name` from `e`.
/// `onnx(out[, prefix, names])`: the nodes computing `out` from the
/// expression; with `prefix`, the variables whose identifiers are in
/// `names` (`der_<x>`, `pre_<v>` included) are read as `<prefix><ident>`
/// (an algebraic loop's unknowns inside its Newton body; session 20).
fn onnx_filter(
    v: &minijinja::Value,
    out: &str,
    prefix: Option<&str>,
    names: Option<&[String]>,
    tables: &[context::TableInfo],
    functions: &[function::FunctionInfo],
) -> Result<String, (String, minijinja::Error)> {
    let Some(e) = v.downcast_object_ref::<context::ExprObject>() else {
        let what = format!("not an expression: {v}");
        let e = minijinja::Error::new(minijinja::ErrorKind::InvalidOperation, what.clone());
        return Err((what, e));
    };
    let names = names.unwrap_or_default();
    let rename = |ident: &str| {
        prefix
            .filter(|_| names.iter().any(|n| n == ident))
            .map(|p| format!("{p}{ident}"))
    };
    onnx::nodes_renamed(&e.0, out, &rename, tables, functions).map_err(|what| {
        let e = minijinja::Error::new(
            minijinja::ErrorKind::InvalidOperation,
            format!("no ONNX translation of {what}"),
        );
        (what, e)
    })
}

/// Text for the inside of an HTML `<script>` or `<style>` element: the
/// sequences that would end the element or open a comment there
/// (`</script`, `</style`, `<!--`) get a backslash, which JavaScript
/// strings and CSS ignore.
fn inline_in_html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('<') {
        out.push_str(&rest[..i]);
        let tail = &rest[i..];
        let lower = tail.as_bytes()[..tail.len().min(8)].to_ascii_lowercase();
        if lower.starts_with(b"</script") || lower.starts_with(b"</style") {
            out.push_str("<\\/");
            rest = &tail[2..];
        } else if let Some(after) = tail.strip_prefix("<!--") {
            out.push_str("<\\!--");
            rest = after;
        } else {
            out.push('<');
            rest = &tail[1..];
        }
    }
    out.push_str(rest);
    out
}

/// A Python string literal.
pub(crate) fn py_string(s: &str) -> String {
    let mut out = String::from("'");
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\'' => out.push_str("\\'"),
            '\n' => out.push_str("\\n"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('\'');
    out
}

/// A Python float literal (`None` for none; `float('inf')`, `float('nan')`).
fn py_float(v: &minijinja::Value) -> Result<String, minijinja::Error> {
    if v.is_none() || v.is_undefined() {
        return Ok("None".to_owned());
    }
    let x = f64::try_from(v.clone())?;
    Ok(if x.is_nan() {
        "float('nan')".to_owned()
    } else if x.is_infinite() {
        if x > 0.0 {
            "float('inf')"
        } else {
            "float('-inf')"
        }
        .to_owned()
    } else {
        format!("{x:?}")
    })
}

fn template_error(target: &TargetSpec, e: &minijinja::Error, span: Span) -> Diagnostic {
    let mut msg = format!("target `{}`: template error: {e}", target.name);
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        msg.push_str(&format!(": {s}"));
        source = s.source();
    }
    Diagnostic::error(codes::EC004, msg, span)
}

/// `EC001`/`EC002` for each feature the model uses and the target lacks.
///
/// A Python target (option `function_dialect` `casadi` or `sympy`) that
/// lists `compiled_functions` still refuses a function whose control flow
/// its loop-free graphs cannot express (a `while` loop, a `for` loop over
/// a run-time range; codegen's function_py.rs, [`function_py::refusal`]).
fn refuse_unsupported(
    target: &TargetSpec,
    dae: &dae::Dae,
    uses: &[context::FeatureUse],
) -> Result<(), Vec<Diagnostic>> {
    let mut out = Vec::new();
    let mut seen = Vec::new();
    let flavor = function_py::Flavor::of_dialect(
        target
            .options
            .get("function_dialect")
            .and_then(toml::Value::as_str),
    );
    for u in uses {
        let mut why = None;
        if let (Feature::CompiledFunctions, Some(name), Some(flavor)) = (u.feature, &u.name, flavor)
            && let Some(f) = dae.functions.iter().find(|f| &f.name == name)
        {
            why = function_py::refusal(&f.body, f.n_inputs, f.n_vars, flavor);
        }
        if (why.is_none() && target.features.iter().any(|f| f == u.feature.key()))
            || seen.contains(&u.feature)
        {
            continue;
        }
        // One diagnostic per feature (at its first use), except algebraic
        // loops: each loop is its own problem.
        if !matches!(
            u.feature,
            Feature::ImplicitBlocks | Feature::CompiledFunctions
        ) {
            seen.push(u.feature);
        }
        let d = if u.feature == Feature::ImplicitBlocks {
            let mut d = Diagnostic::error(
                codes::EC002,
                format!(
                    "target `{}` needs an explicit ODE, but these equations form an algebraic loop that is not solved explicitly",
                    target.name
                ),
                u.span,
            );
            for s in &u.related {
                d = d.with_label(*s, "also in the loop");
            }
            d.with_hint("use a target that accepts the DAE residual form (casadi-mx, casadi-sx, base-modelica)")
        } else if let (Feature::CompiledFunctions, Some(name)) = (u.feature, &u.name) {
            let d = Diagnostic::error(
                codes::EC001,
                format!(
                    "target `{}` cannot express the function `{name}`, {} (it is called as a compiled function, not inlined)",
                    target.name,
                    u.feature.describe()
                ),
                u.span,
            );
            match why {
                Some(why) => d.with_hint(format!(
                    "its body has {why}, which a `{}` graph cannot express (it unrolls `for` loops over ranges known at generation); the jax, js and C targets run it",
                    target.name
                )),
                None => d,
            }
        } else {
            Diagnostic::error(
                codes::EC001,
                format!(
                    "target `{}` cannot express {}",
                    target.name,
                    u.feature.describe()
                ),
                u.span,
            )
        };
        out.push(d);
    }
    if out.is_empty() { Ok(()) } else { Err(out) }
}

#[cfg(test)]
mod tests {
    use super::inline_in_html;

    #[test]
    fn inlined_text_cannot_end_its_element() {
        assert_eq!(
            inline_in_html("a</script>b</STYLE><!--c<d"),
            "a<\\/script>b<\\/STYLE><\\!--c<d"
        );
        assert_eq!(inline_in_html("é<"), "é<");
    }

    /// CONTEXT.md's newest "Version 1.N" entry (the first) is the version
    /// the code declares: the minor number was left at 7 through 1.12.
    #[test]
    fn the_declared_context_version_is_the_documented_one() {
        let doc = include_str!("../../../templates/CONTEXT.md");
        let newest = doc
            .lines()
            .find_map(|l| l.strip_prefix("Version "))
            .and_then(|v| v.split_whitespace().next())
            .expect("CONTEXT.md names its version");
        assert_eq!(
            newest,
            format!(
                "{}.{}",
                crate::context::CONTEXT_VERSION,
                crate::context::CONTEXT_MINOR
            )
        );
    }
}
