//! The one check the server makes on the model before serving it: the
//! 12-byte GLB header (glTF 2.0 binary, magic `glTF`, version 2, length).
//! The page parses the rest; a broken model shows there as an error.

use crate::ViewerError;

/// Checks that `bytes` start with a glTF 2.0 binary header whose length
/// field matches, so that `skylit view` refuses a wrong file before it
/// opens a browser. `file` names the bytes in the error.
pub fn check_glb(file: &str, bytes: &[u8]) -> Result<(), ViewerError> {
    let fail = |what: String| ViewerError::NotGlb {
        file: file.to_string(),
        what,
    };
    let word = |i: usize| {
        bytes
            .get(i..i + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    if bytes.len() < 20 {
        return Err(fail(format!(
            "{} bytes, a GLB has at least 20",
            bytes.len()
        )));
    }
    if &bytes[0..4] != b"glTF" {
        return Err(fail("no 'glTF' magic at the start".into()));
    }
    match word(4) {
        Some(2) => {}
        v => return Err(fail(format!("version {v:?}, expected 2"))),
    }
    match word(8) {
        Some(n) if n as usize == bytes.len() => {}
        Some(n) => {
            return Err(fail(format!(
                "the header says {n} bytes, the file has {}",
                bytes.len()
            )))
        }
        None => return Err(fail("too short for a GLB header".into())),
    }
    // the first chunk must be JSON
    if word(16) != Some(0x4E4F_534A) {
        return Err(fail("first chunk is not JSON".into()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(json: &[u8]) -> Vec<u8> {
        let mut padded = json.to_vec();
        while !padded.len().is_multiple_of(4) {
            padded.push(b' ');
        }
        let total = 12 + 8 + padded.len();
        let mut out = b"glTF".to_vec();
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((padded.len() as u32).to_le_bytes());
        out.extend(0x4E4F_534Au32.to_le_bytes());
        out.extend(padded);
        out
    }

    #[test]
    fn a_minimal_glb_passes() {
        check_glb("m.glb", &glb(br#"{"asset":{"version":"2.0"}}"#)).unwrap();
    }

    #[test]
    fn wrong_magic_length_or_version_is_refused() {
        let good = glb(b"{}");
        let mut bad_magic = good.clone();
        bad_magic[0] = b'x';
        let mut bad_version = good.clone();
        bad_version[4] = 1;
        let mut truncated = good.clone();
        truncated.pop();
        for (bytes, what) in [
            (bad_magic, "magic"),
            (bad_version, "version"),
            (truncated, "bytes"),
            (b"<CityModel>".to_vec(), "at least 20"),
        ] {
            let e = check_glb("m.glb", &bytes).unwrap_err().to_string();
            assert!(e.contains(what), "{e}");
        }
    }
}
