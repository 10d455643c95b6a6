//! Fuzz target over the formatter (issue 5).
//!
//! Input: two bytes that pick a range, then arbitrary bytes decoded as lossy
//! UTF-8. For every input:
//! - nothing panics in `format` or `format_range`;
//! - formatting only changes whitespace: the text without whitespace is the
//!   same before and after, for whole-file and range formatting alike;
//! - whole-file formatting is idempotent and its output has no syntax error;
//! - a range edit lies inside the text, on char boundaries.
#![no_main]

use causa_base::FileId;
use causa_syntax::format::{format, format_range};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (pick, rest) = data.split_at(data.len().min(2));
    let text = String::from_utf8_lossy(rest);
    let squeezed = without_whitespace(&text);
    if let Ok(once) = format(&text) {
        assert_eq!(
            without_whitespace(&once),
            squeezed,
            "format changed more than whitespace"
        );
        assert!(
            !causa_syntax::parse(FileId(0), &once).root().has_error(),
            "formatted text has a syntax error"
        );
        let twice = format(&once).expect("formatted text formats");
        assert_eq!(once, twice, "format is not idempotent");
    }
    let len = text.len();
    let (a, b) = match pick {
        [a, b] => (*a as usize * len / 255, *b as usize * len / 255),
        _ => (0, len),
    };
    let range = a.min(b)..a.max(b);
    if let Ok(edit) = format_range(&text, range) {
        assert!(
            edit.start <= edit.old_end && edit.old_end <= len,
            "edit outside the text"
        );
        assert!(
            text.is_char_boundary(edit.start) && text.is_char_boundary(edit.old_end),
            "edit not on char boundaries"
        );
        let edited = edit.apply(&text);
        assert_eq!(
            without_whitespace(&edited),
            squeezed,
            "format_range changed more than whitespace"
        );
    }
});

fn without_whitespace(text: &str) -> String {
    text.chars().filter(|c| !c.is_whitespace()).collect()
}
