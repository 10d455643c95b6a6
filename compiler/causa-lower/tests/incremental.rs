//! Incremental lowering gives exactly what a full lowering gives (spans and
//! diagnostics included), edit after edit, and reuses the untouched items.

use causa_base::FileId;
use causa_lower::{Previous, Reuse, lower, lower_incremental};
use causa_syntax::TextEdit;
use std::borrow::Cow;

/// A file with every kind of reusable item, nested classes, lowering
/// diagnostics inside items (a bad escape, a mismatched `end` name) and
/// comments.
const TEXT: &str = r#"within Lib;
package P "doc"
  import SI = Modelica.Units.SI;
  model M "a model"
    extends Base(k = 2);
    parameter Real k(min = 0) = 1.5e-1 "gain \q";
    Real x[2](each start = 1), y;
    replaceable model R = Q constrainedby S;
    model Inner
      Real z;
    end Wrong;
  initial equation
    x = {1, 2};
  equation
    der(x) = -k * x; // comment
    for i in 1:2 loop
      if i > 1 then
        y = x[i];
      elseif i < 0 then
        y = 0;
      else
        connect(a.p, b.n);
      end if;
    end for;
    when time > 1 then
      reinit(x[1], 0);
    end when;
    annotation(experiment(StopTime = 1));
  end M;
  function f
    input Real u;
    output Real v;
  algorithm
    v := u;
    for j in 1:3 loop
      while v > 0 loop
        v := v - 1;
        if v < 1 then
          break;
        end if;
      end while;
    end for;
    (v, ) := g(u);
    when initial() then
      v := 2;
    end when;
    return;
  end f;
end P;
"#;

struct Lowered {
    text: String,
    parse: causa_syntax::Parse,
    ast: causa_ir::ast::StoredDefinition,
    reuse: Reuse,
}

fn full(text: &str) -> Lowered {
    let parse = causa_syntax::parse(FileId(3), text);
    let (ast, _, reuse) = lower_incremental(&parse, text, None);
    Lowered {
        text: text.to_owned(),
        parse,
        ast,
        reuse,
    }
}

/// Applies `edit` to `old`, lowers the result incrementally and checks it
/// against a full lowering of the new text.
fn step(old: &Lowered, edit: &TextEdit) -> Lowered {
    let mut parse = old.parse.clone();
    let text = parse.edit(&old.text, edit);
    let parse = parse.reparse(&text);
    // The previous AST borrowed (its items cloned) and owned (moved).
    let borrowed = Previous {
        text: &old.text,
        ast: Cow::Borrowed(&old.ast),
        reuse: &old.reuse,
    };
    let (ast, diags, _) = lower_incremental(&parse, &text, Some(borrowed));
    let (want_ast, want_diags) = lower(&parse, &text);
    assert_eq!(ast, want_ast, "{edit:?}");
    assert_eq!(diags, want_diags, "{edit:?}");
    let owned = Previous {
        text: &old.text,
        ast: Cow::Owned(old.ast.clone()),
        reuse: &old.reuse,
    };
    let (ast, diags, reuse) = lower_incremental(&parse, &text, Some(owned));
    assert_eq!(ast, want_ast, "{edit:?}");
    assert_eq!(diags, want_diags, "{edit:?}");
    Lowered {
        text,
        parse,
        ast,
        reuse,
    }
}

#[test]
fn every_one_character_edit_lowers_as_a_full_lowering() {
    let base = full(TEXT);
    let (_, diags) = lower(&base.parse, TEXT);
    assert_eq!(diags.len(), 2, "the escape and the end name: {diags:?}");
    let mut reused = 0;
    for at in 0..TEXT.len() {
        let edits = [" ", "x", ";", "\"", "(", "1", "end ", "\n"]
            .into_iter()
            .map(|s| (at, s.to_owned()))
            .chain((at < TEXT.len()).then(|| (at + 1, String::new())));
        for (old_end, new_text) in edits {
            let edit = TextEdit {
                start: at,
                old_end,
                new_text,
            };
            let next = step(&base, &edit);
            reused += next.reuse.reused();
            // And back: the record of an incremental lowering serves the
            // next one.
            let undo = TextEdit {
                start: at,
                old_end: at + edit.new_text.len(),
                new_text: TEXT[at..old_end].to_owned(),
            };
            let back = step(&next, &undo);
            assert_eq!(back.ast, base.ast);
        }
    }
    assert!(reused > 10 * TEXT.len(), "only {reused} items were reused");
}

/// A small deterministic generator (no dependency for one test).
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 33) as usize) % n.max(1)
    }
}

#[test]
fn chains_of_random_edits_lower_as_full_lowerings() {
    let mut rng = Lcg(7);
    let pieces = [
        "",
        " ",
        "x",
        "1",
        ";",
        "end",
        "(",
        ")",
        "\"",
        "/*",
        "*/",
        "model A end A;",
        "Real y;",
        "\n  Real z = 1;",
        "equation",
        "if",
        "=",
        ".",
    ];
    for _ in 0..20 {
        let mut cur = full(TEXT);
        for _ in 0..60 {
            let len = cur.text.len();
            let mut start = rng.below(len + 1);
            while !cur.text.is_char_boundary(start) {
                start -= 1;
            }
            let mut old_end = (start + rng.below(8)).min(len);
            while !cur.text.is_char_boundary(old_end) {
                old_end -= 1;
            }
            let edit = TextEdit {
                start,
                old_end,
                new_text: pieces[rng.below(pieces.len())].to_owned(),
            };
            cur = step(&cur, &edit);
        }
    }
}

#[test]
fn a_keystroke_in_a_long_model_reuses_every_other_item() {
    let mut text = String::from("model Big\n");
    for i in 0..500 {
        text.push_str(&format!("  parameter Real k{i} = {i} \"gain {i}\";\n"));
    }
    text.push_str("equation\n");
    for i in 0..500 {
        text.push_str(&format!("  x{i} = k{i} * x{};\n", (i + 1) % 500));
    }
    text.push_str("end Big;\n");
    let base = full(&text);
    let at = text.find("k250 =").expect("k250");
    let next = step(
        &base,
        &TextEdit {
            start: at + 1,
            old_end: at + 1,
            new_text: "9".into(),
        },
    );
    assert_eq!(next.reuse.reused(), 999);
    // A broken statement: everything else is still reused.
    let eq = text.find("x7 = ").expect("x7");
    let broken = step(
        &next,
        &TextEdit {
            start: eq,
            old_end: eq + 2,
            new_text: String::new(),
        },
    );
    assert!(broken.reuse.reused() >= 997, "{}", broken.reuse.reused());
}
