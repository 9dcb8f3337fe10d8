//! Byte offsets ↔ LSP positions (zero-based line, UTF-16 code units into the line).
//!
//! ergc's spans are byte offsets into UTF-8 text; the Language Server Protocol counts columns in
//! UTF-16 code units by default. A character outside the Basic Multilingual Plane (an emoji in a
//! comment) is 4 bytes in UTF-8 and 2 units in UTF-16; `é` is 2 bytes and 1 unit.
//!
//! Lines end at `\n`; a `\r` before it is part of the line break, not of the line, so a position
//! past the end of a line (the protocol allows it) means the end of the line.

use lsp_types::{Position, Range};

use ergc::span::Span;

/// Where each line of a text starts.
#[derive(Clone, Debug)]
pub struct LineIndex {
    /// Byte offset of the first character of each line; `starts[0] == 0`.
    starts: Vec<usize>,
    /// The text's length in bytes.
    len: usize,
}

impl LineIndex {
    /// The index of `text`.
    pub fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.bytes().enumerate().filter(|(_, b)| *b == b'\n').map(|(i, _)| i + 1));
        LineIndex { starts, len: text.len() }
    }

    /// The position of byte `offset` (clamped to the text; an offset inside a character counts
    /// as the start of that character).
    pub fn position(&self, text: &str, offset: usize) -> Position {
        let offset = offset.min(self.len);
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let start = self.starts[line];
        let mut end = offset;
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let character: usize = text[start..end].chars().map(char::len_utf16).sum();
        Position { line: line as u32, character: character as u32 }
    }

    /// The byte offset of `position`: a line past the end is the end of the text, a character
    /// past the end of its line is the end of the line, and a character in the middle of a
    /// surrogate pair is the start of that character.
    pub fn offset(&self, text: &str, position: Position) -> usize {
        let Some(&start) = self.starts.get(position.line as usize) else {
            return self.len;
        };
        let line_end = self.starts.get(position.line as usize + 1).map_or(self.len, |&next| next - 1);
        let line = text[start..line_end].strip_suffix('\r').unwrap_or(&text[start..line_end]);
        let mut units = 0usize;
        for (i, c) in line.char_indices() {
            if units + c.len_utf16() > position.character as usize {
                return start + i;
            }
            units += c.len_utf16();
        }
        start + line.len()
    }

    /// The range of a span.
    pub fn range(&self, text: &str, span: Span) -> Range {
        Range { start: self.position(text, span.start as usize), end: self.position(text, span.end as usize) }
    }

    /// The range of the whole text.
    pub fn whole(&self, text: &str) -> Range {
        Range { start: Position { line: 0, character: 0 }, end: self.position(text, self.len) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pos(line: u32, character: u32) -> Position {
        Position { line, character }
    }

    #[test]
    fn ascii_positions_are_byte_columns() {
        let text = "ab\ncd\n";
        let ix = LineIndex::new(text);
        assert_eq!(ix.position(text, 0), pos(0, 0));
        assert_eq!(ix.position(text, 2), pos(0, 2));
        assert_eq!(ix.position(text, 3), pos(1, 0));
        assert_eq!(ix.position(text, 6), pos(2, 0));
        assert_eq!(ix.position(text, 99), pos(2, 0));
        for offset in 0..=text.len() {
            assert_eq!(ix.offset(text, ix.position(text, offset)), offset);
        }
    }

    #[test]
    fn columns_count_utf16_units() {
        // `é` is 2 bytes / 1 unit, `😀` 4 bytes / 2 units, `→` 3 bytes / 1 unit.
        let text = "// é😀→x\nspec y";
        let ix = LineIndex::new(text);
        let x = text.find('x').unwrap();
        assert_eq!(ix.position(text, x), pos(0, 3 + 1 + 2 + 1));
        assert_eq!(ix.offset(text, pos(0, 7)), x);
        // Inside the surrogate pair: the start of the emoji.
        let emoji = text.find('😀').unwrap();
        assert_eq!(ix.offset(text, pos(0, 5)), emoji);
        // Past the end of the line: the end of the line; past the last line: the end.
        assert_eq!(ix.offset(text, pos(0, 100)), text.find('\n').unwrap());
        assert_eq!(ix.offset(text, pos(5, 0)), text.len());
        for (offset, _) in text.char_indices() {
            assert_eq!(ix.offset(text, ix.position(text, offset)), offset);
        }
    }

    #[test]
    fn crlf_is_a_line_break() {
        let text = "a\r\nb";
        let ix = LineIndex::new(text);
        assert_eq!(ix.position(text, 3), pos(1, 0));
        assert_eq!(ix.offset(text, pos(0, 5)), 1);
        assert_eq!(ix.whole(text).end, pos(1, 1));
    }
}
