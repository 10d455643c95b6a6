//! Signature help for calls of functions in scope: the inputs of the
//! function class, in declaration order (MLS 12.4.1), and the argument the
//! cursor is in.

use super::resolve::{self, Definition, Resolver};
use crate::AnalysisHost;
use causa_base::FileId;
use causa_ir::ast;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Parameter {
    /// `Real u "description"`.
    pub label: String,
    pub documentation: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SignatureInfo {
    /// `Extra(Real u) -> Real y`.
    pub label: String,
    pub documentation: Option<String>,
    pub parameters: Vec<Parameter>,
    pub active_parameter: usize,
}

pub fn signature_help(
    host: &mut AnalysisHost,
    file: FileId,
    offset: usize,
) -> Option<SignatureInfo> {
    let analysis = host.analysis().file(file);
    let text = host.db().text(file).clone();
    // The innermost call whose argument list holds the cursor.
    let root = analysis.parse().root();
    let mut node = root.descendant_for_byte_range(offset, offset)?;
    let (function, args) = loop {
        if node.kind() == "function_call_args" && node.start_byte() < offset {
            let call = node.parent()?;
            if let Some(function) = call.child_by_field_name("function") {
                break (function, node);
            }
        }
        node = node.parent()?;
    };
    let active_parameter =
        count_top_level_commas(&text[args.start_byte()..offset.min(args.end_byte())]);
    // Resolve the last identifier of the called name.
    let name_end = function.end_byte();
    let (_, definition) = Resolver::new(host).definition_at(file, name_end)?;
    let Definition::Class(class) = definition else {
        return None;
    };
    let def = class.class()?;
    let mut parameters = Vec::new();
    let mut outputs = Vec::new();
    for element in resolve::elements(def) {
        let ast::Element::Component(c) = element else {
            continue;
        };
        for decl in &c.clause.components {
            let label = format!("{} {}", c.clause.type_name.to_dotted(), decl.name.name);
            let description: String = decl
                .description
                .strings
                .iter()
                .map(ast::StringLit::value)
                .collect();
            match c.clause.prefix.causality {
                Some(ast::Causality::Input) => parameters.push(Parameter {
                    label,
                    documentation: (!description.is_empty()).then_some(description),
                }),
                Some(ast::Causality::Output) => outputs.push(label),
                None => {}
            }
        }
    }
    let params: Vec<&str> = parameters.iter().map(|p| p.label.as_str()).collect();
    let mut label = format!("{}({})", def.name.name, params.join(", "));
    if !outputs.is_empty() {
        label.push_str(&format!(" -> {}", outputs.join(", ")));
    }
    let documentation = match &def.body {
        ast::ClassBody::Long(long) => {
            let d: String = long.description.iter().map(ast::StringLit::value).collect();
            (!d.is_empty()).then_some(d)
        }
        _ => None,
    };
    Some(SignatureInfo {
        label,
        documentation,
        parameters,
        active_parameter,
    })
}

/// Commas outside nested brackets and strings.
fn count_top_level_commas(text: &str) -> usize {
    let mut depth = 0i32;
    let mut commas = 0;
    let mut in_string = false;
    let mut escaped = false;
    for c in text.chars().skip(1) {
        if in_string {
            match c {
                '\\' if !escaped => escaped = true,
                '"' if !escaped => in_string = false,
                _ => escaped = false,
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth -= 1,
            ',' if depth == 0 => commas += 1,
            _ => {}
        }
    }
    commas
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;

    #[test]
    fn inputs_of_a_function_in_scope() {
        let (mut host, file, offset) = fixture::open(
            "package P\n  function f \"Adds\"\n    input Real a \"first\";\n    input Integer b;\n    output Real y;\n  algorithm\n    y := a + b;\n  end f;\n  model M\n    Real x = f(1, g(2, 3)$0);\n  end M;\nend P;",
        );
        let help = signature_help(&mut host, file, offset).expect("help");
        assert_eq!(help.label, "f(Real a, Integer b) -> Real y");
        assert_eq!(help.active_parameter, 1);
        assert_eq!(help.parameters[0].documentation.as_deref(), Some("first"));
        assert_eq!(help.documentation.as_deref(), Some("Adds"));
    }

    #[test]
    fn library_functions() {
        let (mut host, file, offset) =
            fixture::open("model M\n  Real x = MiniLib.Extra($0);\nend M;");
        let help = signature_help(&mut host, file, offset).expect("help");
        assert_eq!(help.label, "Extra(Real u) -> Real y");
        assert_eq!(help.active_parameter, 0);
    }
}
