//! Merging primitives that share a material into one, so that a model has
//! one draw call per atlas page and material.

use crate::bin_buffer::index_u32;
use crate::{ExportError, Primitive};

/// Merges primitives with the same `material` and `surface` into one each,
/// in the order in which they first appear; vertices and triangles keep
/// their order within each. Primitives merged together must agree on which
/// optional attributes (uv0, uv1, colours, feature ids) they carry.
pub fn merge_by_material(primitives: Vec<Primitive>) -> Result<Vec<Primitive>, ExportError> {
    let mut merged: Vec<Primitive> = Vec::new();
    for p in primitives {
        match merged
            .iter_mut()
            .find(|m| m.material == p.material && m.surface == p.surface)
        {
            Some(target) => append(target, p)?,
            None => merged.push(p),
        }
    }
    Ok(merged)
}

/// Appends `p`'s vertices and triangles to `target`.
fn append(target: &mut Primitive, p: Primitive) -> Result<(), ExportError> {
    let material = target.material;
    let offset = index_u32(
        target.positions_local.len(),
        "vertex count of a merged primitive",
    )?;
    index_u32(
        target.positions_local.len() + p.positions_local.len(),
        "vertex count of a merged primitive",
    )?;

    // optional attributes must be present on both sides or on neither
    fn join<T>(
        a: &mut Option<Vec<T>>,
        b: Option<Vec<T>>,
        material: u32,
        attribute: &'static str,
    ) -> Result<(), ExportError> {
        match (a.as_mut(), b) {
            (Some(a), Some(b)) => a.extend(b),
            (None, None) => {}
            _ => {
                return Err(ExportError::MergeMismatch {
                    material,
                    attribute,
                })
            }
        }
        Ok(())
    }
    join(&mut target.uv0, p.uv0, material, "uv0")?;
    join(&mut target.uv1, p.uv1, material, "uv1")?;
    join(&mut target.colors, p.colors, material, "colors")?;
    join(
        &mut target.feature_ids,
        p.feature_ids,
        material,
        "feature_ids",
    )?;

    target.positions_local.extend(p.positions_local);
    target.normals_local.extend(p.normals_local);
    target
        .indices
        .extend(p.indices.iter().map(|&i| i.saturating_add(offset)));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn triangle(material: u32, z: f32) -> Primitive {
        Primitive {
            positions_local: vec![[0.0, 0.0, z], [1.0, 0.0, z], [0.0, 1.0, z]],
            normals_local: vec![[0.0, 0.0, 1.0]; 3],
            indices: vec![0, 1, 2],
            material,
            ..Default::default()
        }
    }

    #[test]
    fn same_material_becomes_one_primitive_with_offset_indices() {
        let merged =
            merge_by_material(vec![triangle(1, 0.0), triangle(0, 1.0), triangle(1, 2.0)]).unwrap();
        assert_eq!(merged.len(), 2);
        assert_eq!(merged[0].material, 1);
        assert_eq!(merged[0].indices, [0, 1, 2, 3, 4, 5]);
        assert_eq!(merged[0].positions_local[3], [0.0, 0.0, 2.0]);
        assert_eq!(merged[1].material, 0);
    }

    #[test]
    fn mixed_optional_attributes_are_refused() {
        let mut b = triangle(0, 1.0);
        b.uv0 = Some(vec![[0.0; 2]; 3]);
        let err = merge_by_material(vec![triangle(0, 0.0), b]).unwrap_err();
        assert!(matches!(
            err,
            ExportError::MergeMismatch {
                attribute: "uv0",
                ..
            }
        ));
    }
}
