//! A tiny 5×7 bitmap font: just the glyphs the comparison labels need.
//! Each glyph is 7 rows of 5 bits, most significant bit on the left.

/// Glyph cell width and height in font pixels (glyph plus 1 column gap).
pub(crate) const CELL_W: u32 = 6;
/// Glyph height in font pixels.
pub(crate) const CELL_H: u32 = 7;

const GLYPH_A: [u8; 7] = [
    0b01110, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001,
];
const GLYPH_O: [u8; 7] = [
    0b01110, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110,
];
const GLYPH_N_LOWER: [u8; 7] = [
    0b00000, 0b00000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001,
];
const GLYPH_O_LOWER: [u8; 7] = [
    0b00000, 0b00000, 0b01110, 0b10001, 0b10001, 0b10001, 0b01110,
];
const GLYPH_SPACE: [u8; 7] = [0; 7];

/// The glyph of a character; characters without one draw as a space.
pub(crate) fn glyph(c: char) -> [u8; 7] {
    match c {
        'A' => GLYPH_A,
        'O' => GLYPH_O,
        'n' => GLYPH_N_LOWER,
        'o' => GLYPH_O_LOWER,
        _ => GLYPH_SPACE,
    }
}

/// Whether font pixel `(col, row)` of the text is set.
pub(crate) fn is_set(text: &str, col: u32, row: u32) -> bool {
    let Some(c) = text.chars().nth((col / CELL_W) as usize) else {
        return false;
    };
    let x = col % CELL_W;
    row < CELL_H && x < 5 && glyph(c)[row as usize] & (0b10000 >> x) != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_have_ink_where_letters_do() {
        assert!(is_set("A", 0, 3), "crossbar of A");
        assert!(!is_set("A", 2, 4), "inside of A");
        assert!(!is_set(" ", 2, 3));
        assert!(is_set("no", CELL_W + 1, 2), "top of o");
        assert!(!is_set("no", 100, 2), "beyond the text");
    }
}
