//! Byte offset ↔ line/column conversion for one text.

use serde::{Deserialize, Serialize};

/// Zero-based line and column; the column counts UTF-8 bytes from the line start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct LineCol {
    pub line: u32,
    pub col: u32,
}

/// Line start offsets of one text. Lines end at `\n`; a preceding `\r` stays
/// part of the line's text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LineIndex {
    starts: Vec<u32>,
    len: u32,
}

impl LineIndex {
    pub fn new(text: &str) -> LineIndex {
        let mut starts = vec![0];
        starts.extend(
            text.bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i as u32 + 1),
        );
        LineIndex {
            starts,
            len: text.len() as u32,
        }
    }

    pub fn line_count(&self) -> usize {
        self.starts.len()
    }

    /// The line and byte column of `offset` (clamped to the text length).
    pub fn line_col(&self, offset: usize) -> LineCol {
        let offset = (offset as u32).min(self.len);
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        LineCol {
            line: line as u32,
            col: offset - self.starts[line],
        }
    }

    /// The byte offset of a line/column, if it lies inside the text.
    pub fn offset(&self, lc: LineCol) -> Option<usize> {
        let start = *self.starts.get(lc.line as usize)?;
        let end = self
            .starts
            .get(lc.line as usize + 1)
            .copied()
            .unwrap_or(self.len);
        let off = start + lc.col;
        (off <= end).then_some(off as usize)
    }

    /// Byte range of line `line` without its terminating newline.
    pub fn line_range(&self, line: usize) -> Option<std::ops::Range<usize>> {
        let start = *self.starts.get(line)? as usize;
        let end = match self.starts.get(line + 1) {
            Some(&next) => next as usize - 1,
            None => self.len as usize,
        };
        Some(start..end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_offsets() {
        let text = "model A\n  Real x;\r\nend A;";
        let idx = LineIndex::new(text);
        assert_eq!(idx.line_count(), 3);
        assert_eq!(idx.line_col(0), LineCol { line: 0, col: 0 });
        assert_eq!(idx.line_col(10), LineCol { line: 1, col: 2 });
        assert_eq!(idx.line_col(text.len()), LineCol { line: 2, col: 6 });
        for off in 0..=text.len() {
            assert_eq!(idx.offset(idx.line_col(off)), Some(off));
        }
        assert_eq!(idx.line_range(1), Some(8..18));
    }
}
