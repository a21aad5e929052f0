//! The probe points file: CSV with a header `x,y,z,nx,ny,nz`, optionally
//! `id` first; a header of only `x,y,z` (or `id,x,y,z`) means an upward
//! normal. Coordinates are in the model's own CRS and axis order (latitude,
//! longitude, height for geographic CRS); normals in east, north, up.
//! Fields may be quoted (`"a,b"`, `"say ""hi"""`) and are written back
//! quoted where they need it; blank lines and lines starting with `#` are
//! skipped. The typed call is [`crate::probe::probe_points`]; this file is
//! the layer that turns text into its points and back.

use std::path::Path;

/// One probe point as read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbePoint {
    /// 1-based line in the points file.
    pub line: u32,
    /// Position in the source CRS.
    pub p_source: [f64; 3],
    /// Normal in east, north, up (not necessarily unit length).
    pub n_enu: [f64; 3],
}

/// The parsed file.
#[derive(Debug, Clone, PartialEq)]
pub struct PointsFile {
    /// The header fields as written (trimmed, lower case).
    pub header: Vec<String>,
    /// The points.
    pub points: Vec<ProbePoint>,
    /// Every point's fields as written, one after the other.
    text: String,
    /// Where each field ends in `text`: `header.len()` a point.
    ends: Vec<u32>,
}

impl PointsFile {
    /// Point `i`'s fields as written (unquoted, trimmed), repeated in the
    /// output.
    pub fn fields(&self, i: usize) -> impl ExactSizeIterator<Item = &str> + '_ {
        let n = self.header.len();
        (i * n..(i + 1) * n).map(move |k| {
            let start = if k == 0 { 0 } else { self.ends[k - 1] as usize };
            &self.text[start..self.ends[k] as usize]
        })
    }

    /// The points as [`crate::probe::probe_points`] takes them: positions
    /// in the source CRS, normals in east, north, up.
    pub fn positions_normals(&self) -> Vec<(glam::DVec3, glam::DVec3)> {
        self.points
            .iter()
            .map(|p| {
                (
                    glam::DVec3::from_array(p.p_source),
                    glam::DVec3::from_array(p.n_enu),
                )
            })
            .collect()
    }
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
    let err = |line: u64, message: String| PointsError {
        file: file.to_string(),
        line: u32::try_from(line).unwrap_or(u32::MAX),
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut record = csv::ByteRecord::new();
    // the reader's own line count skips comments: a record's line is
    // counted here from the byte where it ends, forward only
    let (mut counted_to, mut line) = (0usize, 1u64);
    let mut line_of_end = |byte: u64| {
        let end = text.as_bytes()[..(byte as usize).min(text.len())]
            .trim_ascii_end()
            .len();
        if end > counted_to {
            line += memchr::memchr_iter(b'\n', &text.as_bytes()[counted_to..end]).count() as u64;
            counted_to = end;
        }
        line
    };
    // the next record that is not blank (a line of spaces reads as one empty field)
    let mut next = |record: &mut csv::ByteRecord| -> Result<Option<u64>, PointsError> {
        loop {
            let more = reader.read_byte_record(record).map_err(|e| {
                let line = e.position().map_or(0, |p| line_of_end(p.byte()));
                err(line, format!("not CSV: {e}"))
            })?;
            if !more {
                return Ok(None);
            }
            let line = line_of_end(reader.position().byte());
            if !(record.len() == 1 && record[0].is_empty()) {
                return Ok(Some(line));
            }
        }
    };
    let Some(header_line) = next(&mut record)? else {
        return Err(err(
            1,
            "empty points file; expected a header x,y,z[,nx,ny,nz]".into(),
        ));
    };
    // the text is UTF-8, and the reader cuts it at ASCII bytes only
    let as_str = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    let header: Vec<String> = record
        .iter()
        .map(|f| {
            as_str(f)
                .trim_start_matches('\u{feff}')
                .to_ascii_lowercase()
        })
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
                    shortened(&header.join(","))
                ),
            ))
        }
    };
    let offset = usize::from(has_id);
    let count = if has_normal { 6 } else { 3 };
    let (mut points, mut fields, mut ends) = (Vec::new(), String::new(), Vec::new());
    while let Some(line) = next(&mut record)? {
        if record.len() != header.len() {
            return Err(err(
                line,
                format!("{} fields, the header has {}", record.len(), header.len()),
            ));
        }
        let mut numbers = [0.0f64; 6];
        for (i, value) in numbers.iter_mut().enumerate().take(count) {
            let field = std::str::from_utf8(&record[offset + i]).unwrap_or("");
            *value = field
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    err(
                        line,
                        format!(
                            "{} = '{}' is not a finite number",
                            header[offset + i],
                            shortened(field)
                        ),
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
        for field in record.iter() {
            fields.push_str(std::str::from_utf8(field).unwrap_or(""));
            let end = u32::try_from(fields.len())
                .map_err(|_| err(line, "fields longer than 4 GiB in all".into()))?;
            ends.push(end);
        }
        points.push(ProbePoint {
            line: u32::try_from(line).unwrap_or(u32::MAX),
            p_source: [numbers[0], numbers[1], numbers[2]],
            n_enu,
        });
    }
    Ok(PointsFile {
        header,
        points,
        text: fields,
        ends,
    })
}

/// Longest line of a points file, bytes (an id and six numbers need far
/// fewer): reading stops at the first longer one, so a file without line
/// ends (`/dev/zero`) costs no memory.
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// Largest points file, bytes (about 10 M points).
pub const MAX_FILE_BYTES: u64 = 1024 * 1024 * 1024;

/// A field as shown in a message: at most 40 characters.
fn shortened(field: &str) -> String {
    match field.char_indices().nth(40) {
        Some((at, _)) => format!("{}… ({} bytes)", &field[..at], field.len()),
        None => field.to_string(),
    }
}

/// Reads and parses a points file.
pub fn read_points(path: &Path) -> Result<PointsFile, PointsError> {
    use std::io::Read;
    let file = path.display().to_string();
    let fail = |line: u32, message: String| PointsError {
        file: file.clone(),
        line,
        message,
    };
    let io = |e: std::io::Error| fail(0, e.to_string());
    let mut input = std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_FILE_BYTES + 1);
    let (mut bytes, mut chunk) = (Vec::new(), vec![0u8; 64 * 1024]);
    let (mut lines, mut line_start) = (1u32, 0usize);
    loop {
        let n = input.read(&mut chunk).map_err(io)?;
        if n == 0 {
            break;
        }
        bytes.extend_from_slice(&chunk[..n]);
        // the line being read must stay short
        let new = bytes.len() - n;
        for at in line_feeds(&bytes[new..]) {
            lines += 1;
            line_start = new + at + 1;
        }
        if bytes.len() - line_start > MAX_LINE_BYTES {
            return Err(fail(
                lines,
                format!(
                    "line longer than {MAX_LINE_BYTES} bytes; a points line is x,y,z[,nx,ny,nz]"
                ),
            ));
        }
        if bytes.len() as u64 > MAX_FILE_BYTES {
            return Err(fail(
                lines,
                format!("file larger than {} MiB; split it", MAX_FILE_BYTES >> 20),
            ));
        }
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        let line = 1 + e.as_bytes()[..e.utf8_error().valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count() as u32;
        fail(line, "not UTF-8 text".into())
    })?;
    parse_points(&file, &text)
}

/// Positions of the line feeds in `bytes`.
fn line_feeds(bytes: &[u8]) -> impl Iterator<Item = usize> + '_ {
    bytes
        .iter()
        .enumerate()
        .filter(|(_, &b)| b == b'\n')
        .map(|(i, _)| i)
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
        assert_eq!(f.fields(1).next(), Some("B"));
        assert_eq!(f.points[1].n_enu, [0.0, 1.0, 0.0]);
    }

    #[test]
    fn quoted_fields_are_read_and_written_back_quoted() {
        let text = "\u{feff}id,x,y,z\n\"Platz, Nord\",1,2,3\n\"say \"\"hi\"\"\",4,5,6\n  \n\"7\",\" 8 \",9,10\n";
        let f = parse_points("p.csv", text).unwrap();
        assert_eq!(f.header, ["id", "x", "y", "z"]);
        let ids: Vec<&str> = (0..3).map(|i| f.fields(i).next().unwrap()).collect();
        assert_eq!(ids, ["Platz, Nord", "say \"hi\"", "7"]);
        assert_eq!(f.points[0].p_source, [1.0, 2.0, 3.0]);
        // a quoted number is a number
        assert_eq!(f.points[2].p_source, [8.0, 9.0, 10.0]);
        assert_eq!(f.points[2].line, 5);
        let estimates = vec![
            skylit_bake::ao::Estimate {
                value: 0.5,
                std_error: 0.01,
                rays_traced: 1,
            };
            3
        ];
        let out = crate::probe::render_csv(&f, &estimates);
        assert_eq!(
            out,
            "id,x,y,z,ao,std_error\n\"Platz, Nord\",1,2,3,0.5000,0.0100\n\"say \"\"hi\"\"\",4,5,6,0.5000,0.0100\n7,8,9,10,0.5000,0.0100\n"
        );
        // and what was written reads back to the same points and ids
        let back = parse_points(
            "out.csv",
            &out.replace(",ao,std_error", "")
                .replace(",0.5000,0.0100", ""),
        )
        .unwrap();
        assert_eq!(
            back.points.iter().map(|p| p.p_source).collect::<Vec<_>>(),
            f.points.iter().map(|p| p.p_source).collect::<Vec<_>>()
        );
        assert_eq!(
            (0..3)
                .map(|i| back.fields(i).next().unwrap())
                .collect::<Vec<_>>(),
            ids
        );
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

    #[test]
    fn issue_14_9_a_huge_field_is_cut_in_the_message() {
        let text = format!("x,y,z\n1,{},3\n", "9".repeat(1 << 20) + "x");
        let e = parse_points("p.csv", &text).unwrap_err().to_string();
        assert!(e.len() < 200, "{} bytes", e.len());
        assert!(e.contains("(1048577 bytes)"), "{e}");
    }

    #[test]
    fn issue_14_3_a_file_without_line_ends_stops_at_the_line_cap() {
        let e = read_points(Path::new("/dev/zero")).unwrap_err();
        assert!(e.message.contains("line longer than"), "{e}");
        let dir = std::env::temp_dir().join(format!("skylit-issue-14-3-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.csv");
        std::fs::write(&path, format!("x,y,z\n1,2,3\n{}\n", "1".repeat(100_000))).unwrap();
        let e = read_points(&path).unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        std::fs::write(&path, b"x,y,z\n1,2,3\n1,\xff,3\n").unwrap();
        assert_eq!(read_points(&path).unwrap_err().line, 3);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
