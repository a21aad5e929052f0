//! Numbers in GML text: `gml:posList` / `gml:pos` (whitespace-separated),
//! GML 2 `gml:coordinates` (with `cs`, `ts`, `decimal`), matrices and
//! colours. No allocation per number; NaN and infinities are refused.

/// Appends every whitespace-separated number of `text` to `out`. On the
/// first token that is not a finite number, returns it (shortened).
pub(crate) fn parse_numbers(text: &str, out: &mut Vec<f64>) -> Result<(), String> {
    for token in text.split_ascii_whitespace() {
        match token.parse::<f64>() {
            Ok(v) if v.is_finite() => out.push(v),
            _ => return Err(shorten(token)),
        }
    }
    Ok(())
}

/// The separators of a GML 2 `gml:coordinates` element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct CoordinateSyntax {
    /// Between the numbers of one tuple (default `,`).
    pub cs: char,
    /// Between tuples (default a space; any whitespace when it is whitespace).
    pub ts: char,
    /// The decimal point (default `.`).
    pub decimal: char,
}

impl Default for CoordinateSyntax {
    fn default() -> Self {
        CoordinateSyntax {
            cs: ',',
            ts: ' ',
            decimal: '.',
        }
    }
}

/// Parses GML 2 coordinates into `out`, returning the tuple dimension (2 or
/// 3, the same for every tuple).
pub(crate) fn parse_coordinates(
    text: &str,
    syntax: CoordinateSyntax,
    out: &mut Vec<f64>,
) -> Result<usize, String> {
    let mut dim = 0usize;
    let tuples: Box<dyn Iterator<Item = &str>> = if syntax.ts.is_whitespace() {
        Box::new(text.split_whitespace())
    } else {
        Box::new(
            text.split(syntax.ts)
                .map(str::trim)
                .filter(|t| !t.is_empty()),
        )
    };
    let mut scratch = String::new();
    for tuple in tuples {
        let mut n = 0;
        for part in tuple.split(syntax.cs) {
            let part = part.trim();
            let number = if syntax.decimal == '.' {
                part
            } else {
                scratch.clear();
                scratch.extend(
                    part.chars()
                        .map(|c| if c == syntax.decimal { '.' } else { c }),
                );
                scratch.as_str()
            };
            match number.parse::<f64>() {
                Ok(v) if v.is_finite() => out.push(v),
                _ => return Err(shorten(part)),
            }
            n += 1;
        }
        if !(2..=3).contains(&n) || (dim != 0 && n != dim) {
            return Err(format!("tuple '{}' has {n} numbers", shorten(tuple)));
        }
        dim = n;
    }
    Ok(dim.max(2))
}

fn shorten(s: &str) -> String {
    s.chars().take(40).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_parse_and_refuse_nan() {
        let mut v = Vec::new();
        parse_numbers(" 1 2.5\n-3e2\t", &mut v).unwrap();
        assert_eq!(v, [1.0, 2.5, -300.0]);
        assert!(parse_numbers("1 NaN", &mut v).is_err());
        assert!(parse_numbers("inf", &mut v).is_err());
        assert!(parse_numbers("1,5", &mut v).is_err());
    }

    #[test]
    fn gml2_coordinates_honour_separators() {
        let mut v = Vec::new();
        let dim = parse_coordinates("1,2,3 4,5,6", CoordinateSyntax::default(), &mut v).unwrap();
        assert_eq!((dim, v.len()), (3, 6));
        v.clear();
        let syntax = CoordinateSyntax {
            cs: ' ',
            ts: ';',
            decimal: ',',
        };
        let dim = parse_coordinates("1,5 2;3 4,25", syntax, &mut v).unwrap();
        assert_eq!((dim, v), (2, vec![1.5, 2.0, 3.0, 4.25]));
        assert!(parse_coordinates("1,2 3", CoordinateSyntax::default(), &mut Vec::new()).is_err());
    }
}
