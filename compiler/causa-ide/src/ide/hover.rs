//! Hover: the declaration under the cursor, with its type, prefixes,
//! description string, unit and binding (from the source text), or a
//! class's header, description and the start of its documentation.

use super::builtins;
use super::resolve::{self, Definition, Resolver};
use crate::AnalysisHost;
use causa_base::FileId;
use causa_ir::ast;
use std::ops::Range;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HoverResult {
    /// Markdown.
    pub markdown: String,
    /// The name the hover is about, in the hovered file.
    pub range: Range<usize>,
}

const MAX_DOC_CHARS: usize = 600;

pub fn hover(host: &mut AnalysisHost, file: FileId, offset: usize) -> Option<HoverResult> {
    let analysis = host.analysis().file(file);
    let text = host.db().text(file).clone();
    let name = resolve::name_at(&analysis, &text, offset)?;
    let range = name.span.range();
    let mut resolver = Resolver::new(host);
    let scope = resolve::enclosing_path(&analysis.ast, offset);
    if let Some(definition) =
        resolver.resolve_parts(file, &analysis, &scope, &name.parts, name.global)
    {
        let markdown = render(&mut resolver, &definition)?;
        return Some(HoverResult { markdown, range });
    }
    // Built-in types and functions.
    if name.parts.len() == 1 {
        let last = &name.parts[0];
        if let Some(doc) = builtins::type_doc(last) {
            return Some(HoverResult {
                markdown: format!("```modelica\ntype {last}\n```\n\n{doc}"),
                range,
            });
        }
        if let Some((signature, doc)) = builtins::function_doc(last) {
            return Some(HoverResult {
                markdown: format!("```modelica\nfunction {signature}\n```\n\n{doc}"),
                range,
            });
        }
    }
    None
}

fn code_block(code: &str) -> String {
    format!("```modelica\n{code}\n```")
}

/// Source text with runs of whitespace collapsed to one space.
fn squash(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn render(resolver: &mut Resolver<'_>, definition: &Definition) -> Option<String> {
    match definition {
        Definition::Component { owner, name } => {
            let text = resolver.host().db().text(owner.file).clone();
            let (element, decl) = resolve::find_component(owner.class()?, name)?;
            // Prefixes and type, then this one declaration.
            let head = &text[element.span.range().start..element.clause.type_name.span.range().end];
            let mut out = code_block(&squash(&format!("{head} {}", &text[decl.span.range()])));
            if let Some(unit) = decl
                .modification
                .as_ref()
                .and_then(|m| string_modifier(m.class_modification.as_ref()?, "unit"))
            {
                out.push_str(&format!("\n\nunit: `{unit}`"));
            }
            if let Some(description) = description(&decl.description.strings) {
                out.push_str(&format!("\n\n{description}"));
            }
            out.push_str(&format!("\n\nIn `{}`", resolver.qualified_name(owner)));
            Some(out)
        }
        Definition::Class(class) => {
            let def = class.class()?;
            let mut header = String::new();
            if def.partial {
                header.push_str("partial ");
            }
            header.push_str(def.kind.keyword());
            header.push(' ');
            header.push_str(&resolver.qualified_name(class));
            let mut out = code_block(&header);
            let (strings, annotation) = match &def.body {
                ast::ClassBody::Long(long) => (
                    long.description.clone(),
                    long.composition.annotation.as_ref(),
                ),
                ast::ClassBody::Short(short) => (
                    short.description.strings.clone(),
                    short.description.annotation.as_ref(),
                ),
                ast::ClassBody::Enumeration(e) => (
                    e.description.strings.clone(),
                    e.description.annotation.as_ref(),
                ),
                ast::ClassBody::Der(d) => (
                    d.description.strings.clone(),
                    d.description.annotation.as_ref(),
                ),
            };
            if let Some(description) = description(&strings) {
                out.push_str(&format!("\n\n{description}"));
            }
            if let Some(info) = annotation.and_then(documentation_info) {
                out.push_str(&format!("\n\n{info}"));
            }
            Some(out)
        }
        Definition::EnumLiteral { owner, name } => {
            let class = resolver.qualified_name(owner);
            Some(code_block(&format!("{class}.{name}")))
        }
    }
}

fn description(strings: &[ast::StringLit]) -> Option<String> {
    let text: String = strings.iter().map(ast::StringLit::value).collect();
    (!text.trim().is_empty()).then_some(text)
}

/// `name = "..."` among the arguments of a class modification.
fn string_modifier(modification: &ast::ClassModification, name: &str) -> Option<String> {
    modification
        .arguments
        .iter()
        .find_map(|argument| match argument {
            ast::Argument::Modification(m) if m.name.to_dotted() == name => {
                match &m.modification.as_ref()?.value.as_ref()?.value {
                    ast::ModificationExpr::Expr(ast::Expr {
                        kind: ast::ExprKind::String(s),
                        ..
                    }) => Some(s.value()),
                    _ => None,
                }
            }
            _ => None,
        })
}

/// The start of `Documentation(info = "...")`, as plain text.
fn documentation_info(annotation: &ast::Annotation) -> Option<String> {
    let documentation =
        annotation
            .modification
            .arguments
            .iter()
            .find_map(|argument| match argument {
                ast::Argument::Modification(m) if m.name.to_dotted() == "Documentation" => {
                    m.modification.as_ref()?.class_modification.as_ref()
                }
                _ => None,
            })?;
    let html = string_modifier(documentation, "info")?;
    let text = strip_html(&html);
    let text = squash(&text);
    if text.is_empty() {
        return None;
    }
    if text.chars().count() > MAX_DOC_CHARS {
        let cut: String = text.chars().take(MAX_DOC_CHARS).collect();
        Some(format!("{cut}…"))
    } else {
        Some(text)
    }
}

fn strip_html(html: &str) -> String {
    let mut out = String::with_capacity(html.len());
    let mut in_tag = false;
    for c in html.chars() {
        match c {
            '<' => {
                in_tag = true;
                out.push(' ');
            }
            '>' => in_tag = false,
            _ if !in_tag => out.push(c),
            _ => {}
        }
    }
    out.replace("&nbsp;", " ")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;

    fn hover_at(text: &str) -> Option<String> {
        let (mut host, file, offset) = fixture::open(text);
        hover(&mut host, file, offset).map(|h| h.markdown)
    }

    #[test]
    fn components_show_their_declaration_unit_and_description() {
        let got = hover_at(
            "model M\n  parameter Real k(unit = \"1/s\") = 2 \"Decay rate\";\n  Real x;\nequation\n  der(x) = -k$0*x;\nend M;",
        )
        .expect("hover");
        assert_eq!(
            got,
            "```modelica\nparameter Real k(unit = \"1/s\") = 2 \"Decay rate\"\n```\n\nunit: `1/s`\n\nDecay rate\n\nIn `M`"
        );
    }

    #[test]
    fn classes_show_header_description_and_documentation() {
        let got = hover_at(
            "package P\n  partial model Base \"A base\"\n    annotation(Documentation(info = \"<html><p>Long <b>text</b>.</p></html>\"));\n  end Base;\n  model M\n    extends Base$0;\n  end M;\nend P;",
        )
        .expect("hover");
        assert_eq!(
            got,
            "```modelica\npartial model P.Base\n```\n\nA base\n\nLong text ."
        );
    }

    #[test]
    fn library_classes_and_builtins() {
        let got = hover_at("model M\n  MiniLib.Single$0 s;\nend M;").expect("hover");
        assert!(
            got.starts_with(
                "```modelica\npackage MiniLib.Single\n```\n\nA package stored in one file"
            ),
            "{got}"
        );
        let got = hover_at("model M\n  Real$0 x;\nend M;").expect("hover");
        assert!(got.contains("Predefined type `Real`"), "{got}");
        let got = hover_at("model M\n  Real x = sin$0(1);\nend M;").expect("hover");
        assert!(got.contains("function sin(u)"), "{got}");
        assert_eq!(hover_at("model M\n  Real x;$0\nend M;"), None);
    }
}
