//! The tile plan's object store: city objects and the late appearances
//! that target them, as the readers handed them on, in one binary file
//! written once by the partition and read back record by record (offset,
//! length) by every tile that bakes or occludes with them. Nothing of the
//! city is held in memory between the two passes but the records' places.
//!
//! Format (little-endian, no padding), one record after another:
//! - object: tag `O`, id, kind, parent (flag + string), line (u32), LoDs
//!   present (u32 count, then major and minor bytes), surfaces (u32 count);
//!   a surface: id (flag + string), type (byte), LoD (two bytes), polygons
//!   (u32 count); a polygon: id, material and texture (flag + u32 each),
//!   line, exterior ring, holes (u32 count, rings); a ring: id, points (u32
//!   count, x y z as f64), texture coordinates (flag, then u v as f32 per
//!   point).
//! - late material: tag `M`, target id, material (u32).
//! - late texture coordinates: tag `T`, polygon id, ring id, texture
//!   (u32), coordinates (u32 count, u v as f32).
//!
//! Strings are a u32 byte length and UTF-8. Decoding checks every length
//! against the bytes left, so a damaged file is an error, never a panic or
//! a huge allocation.

use glam::DVec3;
use skylit_read::{CityObject, LateAppearance, Lod, Polygon, Ring, Surface, SurfaceType};

/// Why a record could not be decoded: the store was damaged on disk.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("object store damaged: {0}")]
pub struct SpillError(pub String);

/// One decoded record.
#[derive(Debug, Clone, PartialEq)]
pub enum Record {
    /// A city object (or a piece of a large ground object).
    Object(CityObject),
    /// Appearance data for a polygon of an object stored earlier.
    Late(LateAppearance),
}

/// A surface type's byte in the store: its place in [`SurfaceType::ALL`]
/// (the match makes a new type a compile error here; a test checks that the
/// two agree).
fn type_code(t: SurfaceType) -> u8 {
    match t {
        SurfaceType::Roof => 0,
        SurfaceType::Wall => 1,
        SurfaceType::Ground => 2,
        SurfaceType::Closure => 3,
        SurfaceType::OuterCeiling => 4,
        SurfaceType::OuterFloor => 5,
        SurfaceType::Door => 6,
        SurfaceType::Window => 7,
        SurfaceType::Interior => 8,
        SurfaceType::Terrain => 9,
        SurfaceType::Traffic => 10,
        SurfaceType::Water => 11,
        SurfaceType::Vegetation => 12,
        SurfaceType::Unclassified => 13,
    }
}

/// Appends the encoding of records to a byte buffer.
#[derive(Debug, Default)]
pub struct Encoder {
    /// The bytes so far.
    pub bytes: Vec<u8>,
}

impl Encoder {
    fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    fn len(&mut self, n: usize) {
        // lengths come from objects in memory, far below 2^32
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }
    fn str(&mut self, s: &str) {
        self.len(s.len());
        self.bytes.extend_from_slice(s.as_bytes());
    }
    fn opt_str(&mut self, s: Option<&str>) {
        match s {
            Some(s) => {
                self.u8(1);
                self.str(s);
            }
            None => self.u8(0),
        }
    }
    fn opt_u32(&mut self, v: Option<u32>) {
        match v {
            Some(v) => {
                self.u8(1);
                self.u32(v);
            }
            None => self.u8(0),
        }
    }
    fn lod(&mut self, l: Lod) {
        self.u8(l.major);
        self.u8(l.minor);
    }
    fn uvs(&mut self, uv: &[[f32; 2]]) {
        self.len(uv.len());
        for [u, v] in uv {
            self.bytes.extend_from_slice(&u.to_le_bytes());
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    fn ring(&mut self, r: &Ring) {
        self.opt_str(r.id.as_deref());
        self.len(r.points.len());
        for p in &r.points {
            for c in [p.x, p.y, p.z] {
                self.bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        match &r.uv {
            Some(uv) => {
                self.u8(1);
                self.uvs(uv);
            }
            None => self.u8(0),
        }
    }

    /// Appends one object.
    pub fn object(&mut self, o: &CityObject) {
        self.u8(b'O');
        self.str(&o.id);
        self.str(&o.kind);
        self.opt_str(o.parent.as_deref());
        self.u32(o.line);
        self.len(o.lods_present.len());
        for l in &o.lods_present {
            self.lod(*l);
        }
        self.len(o.surfaces.len());
        for s in &o.surfaces {
            self.opt_str(s.id.as_deref());
            self.u8(type_code(s.kind));
            self.lod(s.lod);
            self.len(s.polygons.len());
            for p in &s.polygons {
                self.opt_str(p.id.as_deref());
                self.opt_u32(p.material);
                self.opt_u32(p.texture);
                self.u32(p.line);
                self.ring(&p.exterior);
                self.len(p.interiors.len());
                for h in &p.interiors {
                    self.ring(h);
                }
            }
        }
    }

    /// Appends one late appearance.
    pub fn late(&mut self, a: &LateAppearance) {
        match a {
            LateAppearance::Material { target, material } => {
                self.u8(b'M');
                self.str(target);
                self.u32(*material);
            }
            LateAppearance::TexCoords {
                polygon,
                ring,
                texture,
                uv,
            } => {
                self.u8(b'T');
                self.str(polygon);
                self.str(ring);
                self.u32(*texture);
                self.uvs(uv);
            }
        }
    }
}

/// Reads records back from bytes.
pub struct Decoder<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Decoder<'a> {
    /// A decoder over the bytes of one or more records.
    pub fn new(bytes: &'a [u8]) -> Decoder<'a> {
        Decoder { bytes, at: 0 }
    }

    /// True when every byte was read.
    pub fn is_done(&self) -> bool {
        self.at >= self.bytes.len()
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], SpillError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| {
                SpillError(format!(
                    "{n} bytes wanted at {}, {} there",
                    self.at,
                    self.bytes.len() - self.at.min(self.bytes.len())
                ))
            })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, SpillError> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, SpillError> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn f32(&mut self) -> Result<f32, SpillError> {
        Ok(f32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn f64(&mut self) -> Result<f64, SpillError> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    /// A count of items of at least `item_bytes` each: never more than the
    /// bytes left could hold, so a damaged count cannot allocate much.
    fn count(&mut self, item_bytes: usize) -> Result<usize, SpillError> {
        let n = self.u32()? as usize;
        let left = self.bytes.len() - self.at;
        if n.saturating_mul(item_bytes.max(1)) > left {
            return Err(SpillError(format!(
                "count {n} at {} exceeds the {left} bytes left",
                self.at
            )));
        }
        Ok(n)
    }
    fn str(&mut self) -> Result<String, SpillError> {
        let n = self.count(1)?;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|e| SpillError(format!("a string: {e}")))
    }
    fn opt_str(&mut self) -> Result<Option<String>, SpillError> {
        Ok(match self.u8()? {
            0 => None,
            _ => Some(self.str()?),
        })
    }
    fn opt_u32(&mut self) -> Result<Option<u32>, SpillError> {
        Ok(match self.u8()? {
            0 => None,
            _ => Some(self.u32()?),
        })
    }
    fn lod(&mut self) -> Result<Lod, SpillError> {
        Ok(Lod {
            major: self.u8()?,
            minor: self.u8()?,
        })
    }
    fn uvs(&mut self) -> Result<Vec<[f32; 2]>, SpillError> {
        let n = self.count(8)?;
        (0..n).map(|_| Ok([self.f32()?, self.f32()?])).collect()
    }
    fn ring(&mut self) -> Result<Ring, SpillError> {
        let id = self.opt_str()?;
        let n = self.count(24)?;
        let points = (0..n)
            .map(|_| Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?)))
            .collect::<Result<Vec<_>, SpillError>>()?;
        let uv = match self.u8()? {
            0 => None,
            _ => Some(self.uvs()?),
        };
        Ok(Ring { id, points, uv })
    }
    fn polygon(&mut self) -> Result<Polygon, SpillError> {
        let id = self.opt_str()?;
        let material = self.opt_u32()?;
        let texture = self.opt_u32()?;
        let line = self.u32()?;
        let exterior = self.ring()?;
        let n = self.count(6)?;
        let interiors = (0..n)
            .map(|_| self.ring())
            .collect::<Result<Vec<_>, SpillError>>()?;
        Ok(Polygon {
            id,
            exterior,
            interiors,
            material,
            texture,
            line,
            source: None,
        })
    }
    fn surface(&mut self) -> Result<Surface, SpillError> {
        let id = self.opt_str()?;
        let code = self.u8()?;
        let kind = *SurfaceType::ALL
            .get(code as usize)
            .ok_or_else(|| SpillError(format!("surface type {code}")))?;
        let lod = self.lod()?;
        let n = self.count(10)?;
        let polygons = (0..n)
            .map(|_| self.polygon())
            .collect::<Result<Vec<_>, SpillError>>()?;
        Ok(Surface {
            id,
            kind,
            lod,
            polygons,
        })
    }

    /// The next record.
    pub fn record(&mut self) -> Result<Record, SpillError> {
        match self.u8()? {
            b'O' => {
                let id = self.str()?;
                let kind = self.str()?;
                let parent = self.opt_str()?;
                let line = self.u32()?;
                let n = self.count(2)?;
                let lods_present = (0..n)
                    .map(|_| self.lod())
                    .collect::<Result<Vec<_>, SpillError>>()?;
                let n = self.count(5)?;
                let surfaces = (0..n)
                    .map(|_| self.surface())
                    .collect::<Result<Vec<_>, SpillError>>()?;
                Ok(Record::Object(CityObject {
                    id,
                    kind,
                    parent,
                    surfaces,
                    lods_present,
                    line,
                }))
            }
            b'M' => Ok(Record::Late(LateAppearance::Material {
                target: self.str()?,
                material: self.u32()?,
            })),
            b'T' => Ok(Record::Late(LateAppearance::TexCoords {
                polygon: self.str()?,
                ring: self.str()?,
                texture: self.u32()?,
                uv: self.uvs()?,
            })),
            tag => Err(SpillError(format!(
                "record tag {tag} at {}",
                self.at.saturating_sub(1)
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn building() -> CityObject {
        let ring = |id: Option<&str>, z: f64, uv: bool| Ring {
            id: id.map(str::to_string),
            points: vec![
                DVec3::new(391_000.125, 5_820_000.5, z),
                DVec3::new(391_010.0, 5_820_000.5, z),
                DVec3::new(391_010.0, 5_820_010.25, z),
            ],
            uv: uv.then(|| vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
        };
        CityObject {
            id: "BLDG_1".into(),
            kind: "BuildingPart".into(),
            parent: Some("BLDG".into()),
            surfaces: SurfaceType::ALL
                .iter()
                .map(|&kind| Surface {
                    id: Some(format!("s-{}", kind.name())),
                    kind,
                    lod: Lod { major: 2, minor: 2 },
                    polygons: vec![Polygon {
                        id: Some("p".into()),
                        exterior: ring(Some("r"), 34.0, true),
                        interiors: vec![ring(None, 34.5, false)],
                        material: Some(3),
                        texture: None,
                        line: 812,
                        source: None,
                    }],
                })
                .collect(),
            lods_present: vec![Lod::new(1), Lod { major: 2, minor: 2 }],
            line: 800,
        }
    }

    #[test]
    fn records_come_back_as_they_went_in() {
        let mut e = Encoder::default();
        let late = [
            LateAppearance::Material {
                target: "p".into(),
                material: 7,
            },
            LateAppearance::TexCoords {
                polygon: "p".into(),
                ring: "r".into(),
                texture: 2,
                uv: vec![[0.25, 0.5]; 3],
            },
        ];
        e.object(&building());
        for a in &late {
            e.late(a);
        }
        let mut d = Decoder::new(&e.bytes);
        assert_eq!(d.record().unwrap(), Record::Object(building()));
        for a in late {
            assert_eq!(d.record().unwrap(), Record::Late(a));
        }
        assert!(d.is_done());
    }

    #[test]
    fn damaged_bytes_are_errors_not_panics() {
        let mut e = Encoder::default();
        e.object(&building());
        let bytes = e.bytes;
        for cut in [0, 1, 5, bytes.len() / 2, bytes.len() - 1] {
            assert!(Decoder::new(&bytes[..cut]).record().is_err(), "cut {cut}");
        }
        // a count that claims more than the file holds
        let mut huge = bytes.clone();
        huge[1..5].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(Decoder::new(&huge).record().is_err());
        assert!(Decoder::new(b"Z").record().is_err());
    }
}
