//! The binary buffer: buffer views laid end to end, each starting on a
//! 4-byte boundary.
//!
//! 4 bytes is the largest component size skylit writes (f32, u32), so every
//! accessor and every property-table column is aligned as glTF and
//! EXT_structural_metadata require. Padding bytes are zeros.

use crate::gltf_json::BufferView;
use crate::ExportError;

/// Collects buffer views into one buffer (buffer 0).
#[derive(Debug, Default)]
pub(crate) struct BinBuffer {
    bytes: Vec<u8>,
    views: Vec<BufferView>,
}

impl BinBuffer {
    /// Appends one buffer view holding `data`; returns its index.
    pub(crate) fn push_view(
        &mut self,
        data: &[u8],
        byte_stride: Option<u32>,
        target: Option<u32>,
    ) -> Result<u32, ExportError> {
        self.pad_to_4();
        let index = index_u32(self.views.len(), "buffer view count")?;
        self.views.push(BufferView {
            buffer: 0,
            byte_offset: Some(self.bytes.len() as u64),
            byte_length: data.len() as u64,
            byte_stride,
            target,
            name: None,
        });
        self.bytes.extend_from_slice(data);
        Ok(index)
    }

    /// The finished buffer (padded to 4 bytes) and its views.
    pub(crate) fn finish(mut self) -> (Vec<u8>, Vec<BufferView>) {
        self.pad_to_4();
        (self.bytes, self.views)
    }

    fn pad_to_4(&mut self) {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
    }
}

/// A list index as a glTF index, or [`ExportError::TooLarge`].
pub(crate) fn index_u32(n: usize, what: &'static str) -> Result<u32, ExportError> {
    u32::try_from(n).map_err(|_| ExportError::TooLarge {
        what,
        size: n as u64,
        limit: u32::MAX as u64,
    })
}

/// f32 values as little-endian bytes.
pub(crate) fn f32_bytes<const N: usize>(values: &[[f32; N]]) -> Vec<u8> {
    let mut out = Vec::with_capacity(values.len() * N * 4);
    for v in values {
        for c in v {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_start_on_4_byte_boundaries_with_zero_padding() {
        let mut bin = BinBuffer::default();
        bin.push_view(&[1, 2, 3], None, None).unwrap();
        bin.push_view(&[9; 5], None, None).unwrap();
        let (bytes, views) = bin.finish();
        assert_eq!(views[1].byte_offset, Some(4));
        assert_eq!(bytes.len(), 12);
        assert_eq!(&bytes[3..4], &[0]);
        assert_eq!(&bytes[9..12], &[0, 0, 0]);
    }
}
