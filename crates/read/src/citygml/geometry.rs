//! GML geometry inside a city object: polygons and their rings, the
//! aggregates around them (which may carry ids that xlinks name), xlink
//! references, and implicit geometry (template, matrix, reference point).

use glam::DVec3;
use quick_xml::events::BytesStart;

use super::numbers::{parse_coordinates, parse_numbers};
use super::object::{Entry, GeomRange, ImplicitBuild, PolyBuild, RingBuild};
use super::reader::{Frame, Parser, Role};
use crate::diagnostics::Level;
use crate::model::{Lod, Polygon, Ring, SurfaceType};

impl Parser<'_> {
    /// GML-namespace elements. Returns false when the element was skipped.
    pub(super) fn start_gml(
        &mut self,
        local: &str,
        e: &BytesStart,
        parent: Option<Frame>,
        frame: &mut Frame,
    ) -> bool {
        let a = self.attrs_with_srs(e);
        if let Some(d) = a.srs_dim {
            frame.srs_dim = Some(d);
        }
        let parent_role = parent.map(|p| p.role);

        // outside objects only the root envelope matters
        if self.objects.is_empty() {
            match (local, parent_role) {
                ("featureMember" | "featureMembers", _) => frame.role = Role::Member,
                ("boundedBy", Some(Role::Root)) => frame.role = Role::RootBoundedBy,
                ("Envelope", Some(Role::RootBoundedBy)) => {
                    frame.role = Role::RootEnvelope;
                    self.envelope_corners.clear();
                }
                ("lowerCorner" | "upperCorner" | "pos", Some(Role::RootEnvelope)) => {
                    frame.role = Role::Corner;
                    self.start_text();
                }
                _ => {
                    self.skip_subtree();
                    return false;
                }
            }
            return true;
        }

        match local {
            "Polygon" | "Triangle" | "PolygonPatch" | "Rectangle" => {
                frame.role = Role::Polygon;
                let (line, source) = (self.line, self.tag_end);
                let obj = self.objects.last_mut().expect("in object");
                obj.polys.push(PolyBuild {
                    id: a.id,
                    line,
                    source,
                    exterior: None,
                    interiors: Vec::new(),
                    exterior_failed: false,
                });
            }
            "exterior" | "outerBoundaryIs" => match parent_role {
                Some(Role::Polygon) => frame.role = Role::Exterior,
                _ => {
                    // the shell of a solid
                    if let Some(href) = a.href {
                        self.add_ref(frame, &href);
                    }
                }
            },
            "interior" | "innerBoundaryIs" => match parent_role {
                Some(Role::Polygon) => frame.role = Role::Interior,
                // interior shells of solids (and anything else) are left out
                _ => {
                    self.skip_subtree();
                    return false;
                }
            },
            "LinearRing" => match parent_role {
                Some(Role::Exterior) | Some(Role::Interior) => {
                    frame.role = Role::Ring;
                    let obj = self.objects.last_mut().expect("in object");
                    obj.ring = Some(RingBuild {
                        id: a.id,
                        interior: parent_role == Some(Role::Interior),
                        points: Vec::new(),
                        bad: None,
                    });
                }
                _ => {
                    self.skip_subtree();
                    return false;
                }
            },
            "Ring" => {
                self.diag(
                    Level::Warning,
                    "ring-curves-unsupported",
                    self.object_id(),
                    "gml:Ring made of curves is not read".into(),
                );
                self.skip_subtree();
                return false;
            }
            "posList" | "pos" | "coordinates" if parent_role == Some(Role::Ring) => {
                frame.role = match local {
                    "posList" => Role::PosList,
                    "pos" => Role::Pos,
                    _ => {
                        self.syntax = a.syntax.unwrap_or_default();
                        Role::Coordinates
                    }
                };
                self.start_text();
            }
            "pos" if parent_role == Some(Role::RefPoint) => {
                frame.role = Role::RefPos;
                self.start_text();
            }
            "Point" if parent_role == Some(Role::RefPoint) => frame.role = Role::RefPoint,
            "Solid" => {
                frame.role = Role::Solid;
                self.open_geom(a.id, frame);
            }
            "OrientableSurface" => {
                if a.reversed {
                    frame.reversed = !frame.reversed;
                }
                frame.role = Role::Aggregate;
                self.open_geom(a.id, frame);
            }
            "MultiSurface"
            | "CompositeSurface"
            | "Shell"
            | "Surface"
            | "TriangulatedSurface"
            | "Tin"
            | "MultiSolid"
            | "CompositeSolid"
            | "MultiGeometry"
            | "GeometricComplex"
            | "CompositeGeometry"
            | "PolyhedralSurface" => {
                frame.role = Role::Aggregate;
                self.open_geom(a.id, frame);
            }
            "surfaceMember" | "surfaceMembers" | "solidMember" | "solidMembers"
            | "geometryMember" | "geometryMembers" | "baseSurface" | "patches"
            | "trianglePatches" | "polygonPatches" | "element" => {
                if let Some(href) = a.href {
                    self.add_ref(frame, &href);
                }
            }
            "controlPoint" => {
                self.diag(
                    Level::Warning,
                    "tin-control-points-unsupported",
                    self.object_id(),
                    "gml:Tin control points need a triangulation; not read".into(),
                );
                self.skip_subtree();
                return false;
            }
            "boundedBy" => {}
            _ => {
                // envelopes, names, curves, points, anything else without area
                self.skip_subtree();
                return false;
            }
        }
        true
    }

    /// Opens an id range for an aggregate that carries a gml:id.
    fn open_geom(&mut self, id: Option<String>, frame: &mut Frame) {
        let Some(id) = id else { return };
        let obj = self.objects.last_mut().expect("in object");
        obj.geoms.push(GeomRange {
            id,
            start: obj.entries.len() as u32,
            end: u32::MAX,
        });
        frame.geom = Some((obj.geoms.len() - 1) as u32);
    }

    pub(super) fn end_aggregate(&mut self, frame: &Frame) {
        if let (Some(g), Some(obj)) = (frame.geom, self.objects.last_mut()) {
            let end = obj.entries.len() as u32;
            obj.geoms[g as usize].end = end;
        }
    }

    /// The surface slot that geometry under `frame` belongs to.
    pub(super) fn slot_of(&mut self, frame: &Frame) -> u32 {
        let obj = self.objects.last_mut().expect("in object");
        let kind = match frame.surface {
            Some(i) => obj.thematic[i as usize].1,
            None if frame.interior => SurfaceType::Interior,
            None => obj.default_type,
        };
        let lod = frame.lod.or(obj.relief_lod).unwrap_or(Lod::new(0));
        obj.slot_for(frame.surface, kind, lod)
    }

    /// Records an `xlink:href` to geometry.
    pub(super) fn add_ref(&mut self, frame: &Frame, href: &str) {
        let Some(target) = href.trim().strip_prefix('#') else {
            self.diag(
                Level::Warning,
                "xlink-external-ignored",
                self.object_id(),
                format!(
                    "xlink:href '{}' points outside the file; not followed",
                    super::reader::shorten(href)
                ),
            );
            return;
        };
        let slot = self.slot_of(frame);
        let line = self.line;
        let obj = self.objects.last_mut().expect("in object");
        obj.entries.push(Entry::Ref {
            slot,
            target: target.to_string(),
            reversed: frame.reversed,
            line,
        });
    }

    /// Parses the collected coordinates into the open ring.
    pub(super) fn end_coordinates(&mut self, frame: &Frame) {
        self.collecting = false;
        let text = std::mem::take(&mut self.text);
        let mut numbers = std::mem::take(&mut self.objects.last_mut().expect("in object").scratch);
        numbers.clear();
        let parsed: Result<usize, String> = match frame.role {
            Role::Coordinates => parse_coordinates(&text, self.syntax, &mut numbers),
            _ => parse_numbers(&text, &mut numbers).map(|_| {
                match frame.srs_dim {
                    Some(d @ 2..=3) => d as usize,
                    // no dimension given: 3, unless the count only fits 2
                    _ if frame.role == Role::Pos && numbers.len() == 2 => 2,
                    _ if !numbers.len().is_multiple_of(3) && numbers.len().is_multiple_of(2) => 2,
                    _ => 3,
                }
            }),
        };
        let obj = self.objects.last_mut().expect("in object");
        if let Some(ring) = obj.ring.as_mut() {
            match parsed {
                Ok(dim) if numbers.len().is_multiple_of(dim) => {
                    for c in numbers.chunks_exact(dim) {
                        let z = if dim == 3 { c[2] } else { 0.0 };
                        ring.points.push(DVec3::new(c[0], c[1], z));
                    }
                }
                Ok(dim) => {
                    ring.bad.get_or_insert(format!(
                        "{} numbers do not make points of dimension {dim}",
                        numbers.len()
                    ));
                }
                Err(token) => {
                    ring.bad
                        .get_or_insert(format!("'{token}' is not a finite number"));
                }
            }
        }
        obj.scratch = numbers;
        self.text = text;
    }

    /// Closes a ring: drops the repeated closing point, checks it has area
    /// enough to be a ring, hands it to the polygon.
    pub(super) fn end_ring(&mut self, _frame: &Frame) {
        let Some(obj) = self.objects.last_mut() else {
            return;
        };
        let Some(ring) = obj.ring.take() else { return };
        let id = obj.id.clone();
        if obj.polys.is_empty() {
            return;
        }
        let problem = ring.bad.map(|reason| ("ring-bad-coordinates", reason));
        let mut points = ring.points;
        if points.len() > 1 && points.first() == points.last() {
            points.pop();
        }
        let problem = problem.or_else(|| {
            points
                .is_empty()
                .then(|| ("ring-empty", "ring has no points".to_string()))
        });
        if problem.is_none() && points.len() < 3 {
            // kept as written: it has no area, so it yields no triangles later
            let message = format!(
                "ring {} has {} distinct points, needs 3 to have area",
                ring.id.as_deref().unwrap_or(""),
                points.len()
            );
            self.diag(Level::Warning, "ring-degenerate", Some(id.clone()), message);
        }
        let Some(poly) = self.objects.last_mut().and_then(|o| o.polys.last_mut()) else {
            return;
        };
        if let Some((kind, message)) = problem {
            if !ring.interior {
                poly.exterior_failed = true;
            }
            let message = match &ring.id {
                Some(r) => format!("ring {r}: {message}; dropped"),
                None => format!("{message}; ring dropped"),
            };
            self.diag(Level::Error, kind, Some(id), message);
            return;
        }
        let built = Ring {
            id: ring.id,
            points,
            uv: None,
        };
        if ring.interior {
            poly.interiors.push(built);
        } else if poly.exterior.is_none() {
            poly.exterior = Some(built);
        }
    }

    /// Closes a polygon and files it under its surface slot.
    pub(super) fn end_polygon(&mut self, frame: &Frame) {
        let slot = self.slot_of(frame);
        let obj = self.objects.last_mut().expect("in object");
        let Some(p) = obj.polys.pop() else { return };
        let Some(exterior) = p.exterior else {
            if !p.exterior_failed {
                let id = obj.id.clone();
                self.diag_at(
                    Level::Error,
                    "polygon-without-exterior",
                    Some(p.line),
                    Some(id),
                    format!(
                        "polygon {} has no exterior ring; dropped",
                        p.id.as_deref().unwrap_or("")
                    ),
                );
            }
            return;
        };
        let mut poly = Polygon {
            id: p.id,
            exterior,
            interiors: p.interiors,
            material: None,
            texture: None,
            line: p.line,
            source: Some(p.source),
        };
        if frame.reversed {
            reverse_polygon(&mut poly);
        }
        obj.entries.push(Entry::Poly { slot, poly });
    }

    pub(super) fn start_implicit(&mut self, frame: &mut Frame) {
        frame.role = Role::Implicit;
        let obj = self.objects.last_mut().expect("in object");
        obj.implicit = Some(ImplicitBuild {
            start: obj.entries.len(),
            geoms_start: obj.geoms.len(),
            matrix: None,
            ref_point: None,
            template_ref: None,
        });
    }

    pub(super) fn implicit_template_ref(&mut self, href: &str) {
        let id = href.trim().trim_start_matches('#').to_string();
        if let Some(imp) = self.objects.last_mut().and_then(|o| o.implicit.as_mut()) {
            imp.template_ref = Some(id);
        }
    }

    pub(super) fn end_matrix(&mut self) {
        self.collecting = false;
        let mut v = Vec::with_capacity(16);
        let ok = parse_numbers(&self.text, &mut v).is_ok() && v.len() == 16;
        if !ok {
            self.diag(
                Level::Error,
                "implicit-bad-matrix",
                self.object_id(),
                "transformationMatrix needs 16 finite numbers; identity used".into(),
            );
            return;
        }
        let mut m = [0.0; 16];
        m.copy_from_slice(&v);
        if let Some(imp) = self.objects.last_mut().and_then(|o| o.implicit.as_mut()) {
            imp.matrix = Some(m);
        }
    }

    pub(super) fn end_ref_pos(&mut self) {
        self.collecting = false;
        let mut v = Vec::with_capacity(3);
        if parse_numbers(&self.text, &mut v).is_ok() && (2..=3).contains(&v.len()) {
            let p = DVec3::new(v[0], v[1], v.get(2).copied().unwrap_or(0.0));
            if let Some(imp) = self.objects.last_mut().and_then(|o| o.implicit.as_mut()) {
                imp.ref_point = Some(p);
            }
        } else {
            self.diag(
                Level::Error,
                "implicit-bad-reference-point",
                self.object_id(),
                "referencePoint is not a point; origin used".into(),
            );
        }
    }

    /// Expands an implicit geometry: the template (inline or from an
    /// earlier object) moved by the matrix and the reference point.
    pub(super) fn end_implicit(&mut self, frame: &Frame) {
        let slot = self.slot_of(frame);
        let obj = self.objects.last_mut().expect("in object");
        let Some(imp) = obj.implicit.take() else {
            return;
        };
        if let Some(id) = &imp.template_ref {
            match self.cross.templates.get(id) {
                Some(polys) => {
                    for poly in polys {
                        obj.entries.push(Entry::Poly {
                            slot,
                            poly: poly.clone(),
                        });
                    }
                }
                None => {
                    let oid = obj.id.clone();
                    self.diag(
                        Level::Warning,
                        "implicit-template-missing",
                        Some(oid),
                        format!("template geometry #{id} was not found before this object"),
                    );
                    return;
                }
            }
        } else if let Some(g) = obj.geoms.get(imp.geoms_start) {
            // an inline template others may point to: keep it untransformed
            if self.cross.is_referenced(&g.id) {
                let raw: Vec<Polygon> = obj.entries[imp.start..]
                    .iter()
                    .filter_map(|e| match e {
                        Entry::Poly { poly, .. } => Some(poly.clone()),
                        Entry::Ref { .. } => None,
                    })
                    .collect();
                self.cross.templates.insert(g.id.clone(), raw);
            }
        }
        let m = imp.matrix.unwrap_or([
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ]);
        let origin = imp.ref_point.unwrap_or(DVec3::ZERO);
        let transform = |p: DVec3| -> DVec3 {
            let x = m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3];
            let y = m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7];
            let z = m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11];
            let w = m[12] * p.x + m[13] * p.y + m[14] * p.z + m[15];
            let w = if w.abs() > 1e-12 { w } else { 1.0 };
            DVec3::new(x / w, y / w, z / w) + origin
        };
        for entry in &mut obj.entries[imp.start..] {
            if let Entry::Poly { poly, .. } = entry {
                for ring in std::iter::once(&mut poly.exterior).chain(poly.interiors.iter_mut()) {
                    for p in &mut ring.points {
                        *p = transform(*p);
                    }
                }
            }
        }
    }
}

/// Turns a polygon over: every ring runs the other way (and its texture
/// coordinates with it).
pub(super) fn reverse_polygon(poly: &mut Polygon) {
    for ring in std::iter::once(&mut poly.exterior).chain(poly.interiors.iter_mut()) {
        ring.points.reverse();
        if let Some(uv) = ring.uv.as_mut() {
            uv.reverse();
        }
    }
}
