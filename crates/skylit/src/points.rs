//! The probe points file: CSV with a header `x,y,z,nx,ny,nz`, optionally
//! `id` first; a header of only `x,y,z` (or `id,x,y,z`) means an upward
//! normal. Coordinates are in the model's own CRS and axis order (latitude,
//! longitude, height for geographic CRS); normals in east, north, up.
//! Fields are plain (no quoting); blank lines and lines starting with `#`
//! are skipped.

use std::path::Path;

/// One probe point as read, with its original text for the output.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbePoint {
    /// 1-based line in the points file.
    pub line: u32,
    /// The fields as written, repeated in the output.
    pub fields: Vec<String>,
    /// Position in the source CRS.
    pub p_source: [f64; 3],
    /// Normal in east, north, up (not necessarily unit length).
    pub n_enu: [f64; 3],
}

/// The parsed file.
#[derive(Debug, Clone, PartialEq)]
pub struct PointsFile {
    /// The header fields as written.
    pub header: Vec<String>,
    /// The points.
    pub points: Vec<ProbePoint>,
}

/// What is wrong with a points file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct PointsError {
    /// The file.
    pub file: String,
    /// 1-based line.
    pub line: u32,
    /// What is wrong.
    pub message: String,
}

/// Parses a points file's text. `file` names it in errors.
pub fn parse_points(file: &str, text: &str) -> Result<PointsFile, PointsError> {
    let err = |line: u32, message: String| PointsError {
        file: file.to_string(),
        line,
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i as u32 + 1, l.trim_start_matches('\u{feff}').trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(err(
            1,
            "empty points file; expected a header x,y,z[,nx,ny,nz]".into(),
        ));
    };
    let header: Vec<String> = header
        .split(',')
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    let names: Vec<&str> = header.iter().map(String::as_str).collect();
    let (has_id, has_normal) = match names.as_slice() {
        ["x", "y", "z"] => (false, false),
        ["id", "x", "y", "z"] => (true, false),
        ["x", "y", "z", "nx", "ny", "nz"] => (false, true),
        ["id", "x", "y", "z", "nx", "ny", "nz"] => (true, true),
        _ => {
            return Err(err(
                header_line,
                format!(
                    "header is '{}'; expected x,y,z or x,y,z,nx,ny,nz, optionally with id first",
                    header.join(",")
                ),
            ))
        }
    };
    let mut points = Vec::new();
    for (line, text) in lines {
        let fields: Vec<String> = text.split(',').map(|s| s.trim().to_string()).collect();
        if fields.len() != header.len() {
            return Err(err(
                line,
                format!("{} fields, the header has {}", fields.len(), header.len()),
            ));
        }
        let offset = usize::from(has_id);
        let mut numbers = [0.0f64; 6];
        let count = if has_normal { 6 } else { 3 };
        for (i, value) in numbers.iter_mut().enumerate().take(count) {
            let field = &fields[offset + i];
            *value = field
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    err(
                        line,
                        format!("{} = '{field}' is not a finite number", header[offset + i]),
                    )
                })?;
        }
        let n_enu = if has_normal {
            [numbers[3], numbers[4], numbers[5]]
        } else {
            [0.0, 0.0, 1.0]
        };
        if n_enu.iter().map(|c| c * c).sum::<f64>() < 1e-12 {
            return Err(err(line, "normal has zero length".into()));
        }
        points.push(ProbePoint {
            line,
            fields,
            p_source: [numbers[0], numbers[1], numbers[2]],
            n_enu,
        });
    }
    Ok(PointsFile { header, points })
}

/// Reads and parses a points file.
pub fn read_points(path: &Path) -> Result<PointsFile, PointsError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| PointsError {
        file: file.clone(),
        line: 0,
        message: e.to_string(),
    })?;
    parse_points(&file, &text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_three_header_forms() {
        let f = parse_points("p.csv", "x,y,z\n1,2,3\n").unwrap();
        assert_eq!(f.points[0].n_enu, [0.0, 0.0, 1.0]);
        let f = parse_points(
            "p.csv",
            "id,x,y,z,nx,ny,nz\nA,1,2,3,1,0,0\n\n# c\nB,4,5,6,0,1,0\n",
        )
        .unwrap();
        assert_eq!(f.points.len(), 2);
        assert_eq!(f.points[1].line, 5);
        assert_eq!(f.points[1].fields[0], "B");
        assert_eq!(f.points[1].n_enu, [0.0, 1.0, 0.0]);
    }

    #[test]
    fn a_malformed_line_is_an_error_naming_the_line() {
        let e = parse_points("p.csv", "x,y,z\n1,2,3\n1,zwei,3\n").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.to_string().starts_with("p.csv:3: y = 'zwei'"), "{e}");
        let e = parse_points("p.csv", "x,y,z\n1,2\n").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(parse_points("p.csv", "a,b\n").is_err());
        assert!(parse_points("p.csv", "x,y,z,nx,ny,nz\n1,2,3,0,0,0\n").is_err());
        assert!(parse_points("p.csv", "x,y,z\n1,NaN,3\n").is_err());
    }
}
