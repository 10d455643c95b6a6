//! The one place where UTF-8 byte offsets and LSP positions meet
//! (STYLE.md: "converted to LSP UTF-16 positions in exactly one function").
//!
//! [`offset_to_position`] and its inverse [`position_to_offset`] are the only
//! functions that know about UTF-16; every range and span conversion in the
//! server goes through them. Lines end at `\n`, `\r\n` or `\r`, as LSP says
//! (ropey is built with `cr_lines` and without `unicode_lines` for that).

use causa_base::Span;
use ropey::Rope;
use tower_lsp_server::ls_types::{Position, Range};

/// The LSP position (UTF-16 column) of a byte offset. Offsets past the end
/// are clamped; an offset inside a character maps to that character's start.
pub fn offset_to_position(rope: &Rope, offset: usize) -> Position {
    let offset = offset.min(rope.len_bytes());
    let char_idx = rope.byte_to_char(offset);
    let line = rope.char_to_line(char_idx);
    let line_start = rope.line_to_char(line);
    let column = rope.char_to_utf16_cu(char_idx) - rope.char_to_utf16_cu(line_start);
    Position::new(line as u32, column as u32)
}

/// The byte offset of an LSP position. A line past the end maps to the end
/// of the text; a column past the end of its line maps to the line's end
/// (before its line break), as the protocol asks.
pub fn position_to_offset(rope: &Rope, position: Position) -> usize {
    let line = position.line as usize;
    if line >= rope.len_lines() {
        return rope.len_bytes();
    }
    let line_start = rope.line_to_char(line);
    let line_slice = rope.line(line);
    let mut line_len = line_slice.len_chars();
    // Exclude the line break.
    while line_len > 0 {
        let c = line_slice.char(line_len - 1);
        if c == '\n' || c == '\r' {
            line_len -= 1;
        } else {
            break;
        }
    }
    let start_cu = rope.char_to_utf16_cu(line_start);
    let end_cu = rope.char_to_utf16_cu(line_start + line_len);
    let target_cu = (start_cu + position.character as usize).min(end_cu);
    // A column in the middle of a surrogate pair rounds down.
    let char_idx = rope.utf16_cu_to_char(target_cu);
    rope.char_to_byte(char_idx)
}

pub fn range_to_lsp(rope: &Rope, range: std::ops::Range<usize>) -> Range {
    Range::new(
        offset_to_position(rope, range.start),
        offset_to_position(rope, range.end),
    )
}

pub fn span_to_range(rope: &Rope, span: Span) -> Range {
    range_to_lsp(rope, span.range())
}

pub fn range_from_lsp(rope: &Rope, range: Range) -> std::ops::Range<usize> {
    let start = position_to_offset(rope, range.start);
    let end = position_to_offset(rope, range.end);
    start.min(end)..end.max(start)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utf16_columns_round_trip() {
        // `Ä` is 2 bytes / 1 unit, `𝄞` is 4 bytes / 2 units.
        let text = "model Ä\r\n  Real 𝄞x;\nend Ä;";
        let rope = Rope::from_str(text);
        assert_eq!(offset_to_position(&rope, 6), Position::new(0, 6));
        assert_eq!(offset_to_position(&rope, 8), Position::new(0, 7));
        let x = text.find('x').expect("x");
        assert_eq!(offset_to_position(&rope, x), Position::new(1, 9));
        assert_eq!(position_to_offset(&rope, Position::new(1, 9)), x);
        // Inside the surrogate pair: rounds down to the character.
        assert_eq!(
            position_to_offset(&rope, Position::new(1, 8)),
            text.find('𝄞').expect("clef")
        );
        // Past the end of the line: the line's end, before `\r\n`.
        assert_eq!(position_to_offset(&rope, Position::new(0, 99)), 8);
        // Past the last line: the end of the text.
        assert_eq!(position_to_offset(&rope, Position::new(99, 0)), text.len());
        for offset in [0, 5, 8, 10, x, text.len()] {
            assert_eq!(
                position_to_offset(&rope, offset_to_position(&rope, offset)),
                offset
            );
        }
    }

    #[test]
    fn lone_carriage_returns_end_lines() {
        let rope = Rope::from_str("a\rb\u{2028}c");
        assert_eq!(offset_to_position(&rope, 2), Position::new(1, 0));
        // U+2028 is not a line break for LSP.
        assert_eq!(offset_to_position(&rope, 6), Position::new(1, 2));
    }
}
