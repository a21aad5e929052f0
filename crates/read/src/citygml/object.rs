//! One city object while it is read, and how it becomes a [`CityObject`]:
//! xlinks resolved (a polygon that a solid and a thematic surface share is
//! counted once, in the thematic surface), geometry that other objects
//! reference kept aside, appearance applied, LoD chosen, handed on.
//!
//! An object whose xlink names geometry defined further down the file waits
//! (at most [`MAX_DEFERRED`] of them) until that geometry has been read.

use std::collections::{HashMap, HashSet};

use glam::DVec3;

use super::geometry::reverse_polygon;
use super::names::object_default_surface;
use super::prescan::id_hash;
use super::reader::Parser;
use crate::diagnostics::Level;
use crate::model::{CityObject, Lod, Polygon, Ring, Surface, SurfaceType};

/// Objects that may wait for forward references at once; beyond that the
/// oldest goes out with its references missing.
pub(crate) const MAX_DEFERRED: usize = 1000;

/// Deepest chain of xlinks followed (geometry → aggregate → geometry …).
const MAX_XLINK_DEPTH: u32 = 32;

/// A polygon being read.
#[derive(Debug)]
pub(crate) struct PolyBuild {
    pub id: Option<String>,
    pub line: u32,
    /// Offset just past the start tag (see [`crate::Polygon::source`]).
    pub source: u64,
    pub exterior: Option<Ring>,
    pub interiors: Vec<Ring>,
    /// The exterior ring was broken (already reported).
    pub exterior_failed: bool,
}

/// A ring being read.
#[derive(Debug)]
pub(crate) struct RingBuild {
    pub id: Option<String>,
    pub interior: bool,
    pub points: Vec<DVec3>,
    /// Why the coordinates are unusable, if they are.
    pub bad: Option<String>,
}

/// An implicit geometry being read.
#[derive(Debug)]
pub(crate) struct ImplicitBuild {
    /// First entry of the inline template.
    pub start: usize,
    /// First geometry id range opened inside.
    pub geoms_start: usize,
    pub matrix: Option<[f64; 16]>,
    pub ref_point: Option<DVec3>,
    /// The template is elsewhere: its id.
    pub template_ref: Option<String>,
}

/// A group of polygons of one kind and LoD: one [`Surface`] in the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Slot {
    /// The thematic surface instance, if the polygons belong to one.
    pub thematic: Option<u32>,
    pub kind: SurfaceType,
    pub lod: Lod,
}

/// A polygon or a reference to geometry, in document order.
#[derive(Debug)]
pub(crate) enum Entry {
    Poly {
        slot: u32,
        poly: Polygon,
    },
    Ref {
        slot: u32,
        target: String,
        reversed: bool,
        line: u32,
    },
}

/// Entries `start..end` lie inside the geometry element with this gml:id.
#[derive(Debug)]
pub(crate) struct GeomRange {
    pub id: String,
    pub start: u32,
    pub end: u32,
}

/// A city object while it is read.
#[derive(Debug)]
pub(crate) struct ObjectBuild {
    pub id: String,
    pub kind: &'static str,
    pub parent: Option<String>,
    pub line: u32,
    /// Type of geometry outside thematic surfaces.
    pub default_type: SurfaceType,
    /// From a relief's `lod` element.
    pub relief_lod: Option<Lod>,
    /// Thematic surface instances: gml:id and type.
    pub thematic: Vec<(Option<String>, SurfaceType)>,
    pub slots: Vec<Slot>,
    pub entries: Vec<Entry>,
    pub geoms: Vec<GeomRange>,
    pub polys: Vec<PolyBuild>,
    pub ring: Option<RingBuild>,
    pub implicit: Option<ImplicitBuild>,
    /// Reused number buffer.
    pub scratch: Vec<f64>,
}

impl ObjectBuild {
    pub fn new(id: String, kind: &'static str, parent: Option<String>, line: u32) -> Self {
        ObjectBuild {
            id,
            kind,
            parent,
            line,
            default_type: object_default_surface(kind),
            relief_lod: None,
            thematic: Vec::new(),
            slots: Vec::new(),
            entries: Vec::new(),
            geoms: Vec::new(),
            polys: Vec::new(),
            ring: None,
            implicit: None,
            scratch: Vec::new(),
        }
    }

    /// The slot for this surface, kind and LoD, made when first needed.
    pub fn slot_for(&mut self, thematic: Option<u32>, kind: SurfaceType, lod: Lod) -> u32 {
        let want = Slot {
            thematic,
            kind,
            lod,
        };
        if let Some(i) = self.slots.iter().rposition(|s| *s == want) {
            return i as u32;
        }
        self.slots.push(want);
        (self.slots.len() - 1) as u32
    }
}

/// Geometry shared across objects.
#[derive(Debug, Default)]
pub(crate) struct CrossRefs {
    /// Hash of an id → xlinks to it not yet resolved (from the first look).
    remaining: HashMap<u64, u32>,
    /// Hashes of referenced ids that the file defines.
    defined: HashSet<u64>,
    /// Geometry of finished objects that xlinks still want, by id.
    pub store: HashMap<String, Vec<Polygon>>,
    /// Implicit geometry templates (untransformed), by id.
    pub templates: HashMap<String, Vec<Polygon>>,
    /// Objects waiting for geometry defined later.
    pub deferred: Vec<ObjectBuild>,
    /// Grows whenever `store` gets geometry: waiting objects are retried
    /// only then.
    pub store_version: u64,
    retried_at: u64,
}

impl CrossRefs {
    pub fn new(remaining: HashMap<u64, u32>, defined: HashSet<u64>) -> Self {
        CrossRefs {
            remaining,
            defined,
            ..CrossRefs::default()
        }
    }

    /// Some xlink still wants this id.
    pub fn is_referenced(&self, id: &str) -> bool {
        self.remaining.get(&id_hash(id)).is_some_and(|&n| n > 0)
    }

    /// One xlink to `id` was resolved.
    fn consume(&mut self, id: &str) {
        let h = id_hash(id);
        if let Some(n) = self.remaining.get_mut(&h) {
            *n = n.saturating_sub(1);
            if *n == 0 {
                self.remaining.remove(&h);
                self.store.remove(id);
            }
        }
    }
}

/// What a local id names.
#[derive(Clone, Copy)]
enum Local {
    Poly(usize),
    Range(usize, usize),
    /// A thematic surface instance: all its polygons.
    Surface(u32),
}

/// Where every polygon of an object ends up.
struct Resolved {
    /// Slot of each entry (refs: unused).
    owner: Vec<u32>,
    /// Polygons to turn over (a thematic surface uses them reversed).
    flip: Vec<bool>,
    /// Copies of geometry from other objects: slot and polygon.
    extra: Vec<(u32, Polygon)>,
}

impl Parser<'_> {
    /// An object's end tag: finish it, or drop it when it broke.
    pub(super) fn end_object(&mut self) {
        let Some(obj) = self.objects.pop() else {
            return;
        };
        if let Some(reason) = self.broken_reason.clone() {
            self.diag_at(
                Level::Error,
                "object-malformed",
                Some(obj.line),
                Some(obj.id.clone()),
                format!("{} {} is malformed and skipped: {reason}", obj.kind, obj.id),
            );
            if self.objects.is_empty() {
                self.broken_reason = None;
            }
            return;
        }
        // its own geometry is final: other objects may take it now, even
        // when this one has to wait for theirs
        self.export_shared(&obj);
        self.finish_object(obj, false);
        if !self.cross.deferred.is_empty() && self.cross.retried_at != self.cross.store_version {
            self.cross.retried_at = self.cross.store_version;
            self.flush_deferred(false);
        }
    }

    /// Resolves, applies appearance and emits `obj`; defers it when it
    /// waits for geometry further down the file.
    fn finish_object(&mut self, mut obj: ObjectBuild, final_try: bool) {
        let Some(resolved) = self.resolve(&mut obj, final_try) else {
            self.cross.deferred.push(obj);
            if self.cross.deferred.len() > MAX_DEFERRED {
                let oldest = self.cross.deferred.remove(0);
                self.finish_object(oldest, true);
            }
            return;
        };
        self.apply_appearance(&mut obj, &resolved.owner);
        self.record_emitted(&obj);
        self.emit(obj, resolved);
    }

    /// Retries waiting objects (all of them, references missing or not,
    /// when `final_try`).
    pub(super) fn flush_deferred(&mut self, final_try: bool) {
        let waiting = std::mem::take(&mut self.cross.deferred);
        for obj in waiting {
            self.finish_object(obj, final_try);
        }
    }

    /// Follows the object's xlinks. `None`: a target is defined further
    /// down and this is not the final try.
    fn resolve(&mut self, obj: &mut ObjectBuild, final_try: bool) -> Option<Resolved> {
        let n = obj.entries.len();
        let mut owner: Vec<u32> = obj
            .entries
            .iter()
            .map(|e| match e {
                Entry::Poly { slot, .. } | Entry::Ref { slot, .. } => *slot,
            })
            .collect();
        let mut flip = vec![false; n];
        let mut extra = Vec::new();
        let has_refs = obj.entries.iter().any(|e| matches!(e, Entry::Ref { .. }));
        if !has_refs {
            return Some(Resolved { owner, flip, extra });
        }

        // index the object's own ids
        let mut local: HashMap<&str, Local> = HashMap::new();
        for (i, e) in obj.entries.iter().enumerate() {
            if let Entry::Poly {
                poly: Polygon { id: Some(id), .. },
                ..
            } = e
            {
                local.entry(id.as_str()).or_insert(Local::Poly(i));
            }
        }
        for g in &obj.geoms {
            let end = (g.end as usize).min(n);
            local
                .entry(g.id.as_str())
                .or_insert(Local::Range(g.start as usize, end));
        }
        for (ti, (id, _)) in obj.thematic.iter().enumerate() {
            if let Some(id) = id {
                local
                    .entry(id.as_str())
                    .or_insert(Local::Surface(ti as u32));
            }
        }

        // follow every reference: a target met again on the way down is a
        // cycle, one met again on another branch is only shared (not
        // reported), and chains deeper than MAX_XLINK_DEPTH are cut
        struct Followed {
            entry: usize,
            targets: Vec<usize>,
            missing: Vec<String>,
            cycle: bool,
            too_deep: bool,
        }
        enum Step<'a> {
            Enter(&'a str, u32),
            Leave(&'a str),
        }
        let mut followed = Vec::new();
        for (i, e) in obj.entries.iter().enumerate() {
            let Entry::Ref { target, .. } = e else {
                continue;
            };
            let mut f = Followed {
                entry: i,
                targets: Vec::new(),
                missing: Vec::new(),
                cycle: false,
                too_deep: false,
            };
            let mut stack = vec![Step::Enter(target.as_str(), 0)];
            let mut on_path: HashSet<&str> = HashSet::new();
            let mut visited: HashSet<&str> = HashSet::new();
            while let Some(step) = stack.pop() {
                let (t, depth) = match step {
                    Step::Leave(t) => {
                        on_path.remove(t);
                        continue;
                    }
                    Step::Enter(t, depth) => (t, depth),
                };
                if on_path.contains(t) {
                    f.cycle = true;
                    continue;
                }
                if depth > MAX_XLINK_DEPTH {
                    f.too_deep = true;
                    continue;
                }
                if !visited.insert(t) {
                    continue;
                }
                on_path.insert(t);
                stack.push(Step::Leave(t));
                match local.get(t) {
                    Some(Local::Poly(j)) => f.targets.push(*j),
                    Some(Local::Range(s, end)) => {
                        for k in *s..*end {
                            match &obj.entries[k] {
                                Entry::Poly { .. } => f.targets.push(k),
                                Entry::Ref { target, .. } => {
                                    stack.push(Step::Enter(target.as_str(), depth + 1))
                                }
                            }
                        }
                    }
                    Some(Local::Surface(ti)) => {
                        for (k, e) in obj.entries.iter().enumerate() {
                            if let Entry::Poly { slot, .. } = e {
                                if obj.slots[*slot as usize].thematic == Some(*ti) {
                                    f.targets.push(k);
                                }
                            }
                        }
                    }
                    None => f.missing.push(t.to_string()),
                }
            }
            followed.push(f);
        }

        // wait when geometry defined further down is needed
        if !final_try {
            let waits = followed.iter().flat_map(|f| &f.missing).any(|id| {
                !self.cross.store.contains_key(id) && self.cross.defined.contains(&id_hash(id))
            });
            if waits {
                return None;
            }
        }

        // thematic surfaces take over the polygons they share with solids;
        // geometry of other objects comes in once however often this
        // object names it (a thematic surface's reference wins, as above)
        let mut problems: Vec<(&'static str, u32, String)> = Vec::new();
        // (first line, first target, how many) of cycles and of deep chains
        let mut cycles: Option<(u32, String, u32)> = None;
        let mut deep: Option<(u32, String, u32)> = None;
        let mut brought: HashMap<String, (std::ops::Range<usize>, bool)> = HashMap::new();
        for f in &followed {
            let Entry::Ref {
                slot,
                target,
                reversed,
                line,
            } = &obj.entries[f.entry]
            else {
                continue;
            };
            let thematic = obj.slots[*slot as usize].thematic.is_some();
            for &t in &f.targets {
                let current = owner[t] as usize;
                if thematic && obj.slots[current].thematic.is_none() {
                    owner[t] = *slot;
                    flip[t] ^= *reversed;
                }
            }
            for (flag, seen) in [(f.cycle, &mut cycles), (f.too_deep, &mut deep)] {
                if flag {
                    seen.get_or_insert((*line, target.clone(), 0)).2 += 1;
                }
            }
            if f.missing.is_empty() || local.contains_key(target.as_str()) {
                self.cross.consume(target);
            }
            for id in &f.missing {
                if let Some((range, was_reversed)) = brought.get_mut(id) {
                    let had_thematic = extra[range.clone()]
                        .first()
                        .is_some_and(|(s, _)| obj.slots[*s as usize].thematic.is_some());
                    if thematic && !had_thematic {
                        for (s, p) in &mut extra[range.clone()] {
                            *s = *slot;
                            if *was_reversed != *reversed {
                                reverse_polygon(p);
                            }
                        }
                        *was_reversed = *reversed;
                    }
                    self.cross.consume(id);
                    continue;
                }
                match self.cross.store.get(id) {
                    Some(polys) => {
                        let start = extra.len();
                        for p in polys {
                            let mut p = p.clone();
                            if *reversed {
                                reverse_polygon(&mut p);
                            }
                            extra.push((*slot, p));
                        }
                        brought.insert(id.clone(), (start..extra.len(), *reversed));
                        self.cross.consume(id);
                    }
                    None => problems.push((
                        "xlink-target-missing",
                        *line,
                        format!("xlink:href #{id} names no geometry that could be found"),
                    )),
                }
            }
        }
        let others = |n: u32| match n {
            1 => String::new(),
            n => format!(" ({} references of this object in all)", n),
        };
        if let Some((line, target, n)) = cycles {
            problems.push((
                "xlink-cycle",
                line,
                format!(
                    "xlink:href #{target} leads around in a cycle; followed once{}",
                    others(n)
                ),
            ));
        }
        if let Some((line, target, n)) = deep {
            problems.push((
                "xlink-chain-too-long",
                line,
                format!(
                    "xlink:href #{target} starts a chain of more than {MAX_XLINK_DEPTH} links; \
                     followed {MAX_XLINK_DEPTH}{}",
                    others(n)
                ),
            ));
        }
        for (kind, line, message) in problems {
            self.diag_at(
                Level::Warning,
                kind,
                Some(line),
                Some(obj.id.clone()),
                message,
            );
        }
        for (i, e) in obj.entries.iter_mut().enumerate() {
            if let Entry::Poly { poly, .. } = e {
                if flip[i] {
                    reverse_polygon(poly);
                }
            }
        }
        Some(Resolved { owner, flip, extra })
    }

    /// Keeps aside the geometry that xlinks in other objects still want.
    fn export_shared(&mut self, obj: &ObjectBuild) {
        for e in &obj.entries {
            if let Entry::Poly {
                poly: poly @ Polygon { id: Some(id), .. },
                ..
            } = e
            {
                if self.cross.is_referenced(id) {
                    self.cross.store.insert(id.clone(), vec![poly.clone()]);
                    self.cross.store_version += 1;
                }
            }
        }
        for g in &obj.geoms {
            if self.cross.is_referenced(&g.id) {
                let end = (g.end as usize).min(obj.entries.len());
                let polys: Vec<Polygon> = obj.entries[g.start as usize..end]
                    .iter()
                    .filter_map(|e| match e {
                        Entry::Poly { poly, .. } => Some(poly.clone()),
                        Entry::Ref { .. } => None,
                    })
                    .collect();
                self.cross.store.insert(g.id.clone(), polys);
                self.cross.store_version += 1;
            }
        }
    }

    /// Builds the [`CityObject`], chooses the LoD and hands it on.
    fn emit(&mut self, obj: ObjectBuild, resolved: Resolved) {
        let ObjectBuild {
            id,
            kind,
            parent,
            line,
            thematic,
            slots,
            entries,
            ..
        } = obj;
        let mut surfaces: Vec<Surface> = slots
            .iter()
            .map(|s| Surface {
                id: s.thematic.and_then(|t| thematic[t as usize].0.clone()),
                kind: s.kind,
                lod: s.lod,
                polygons: Vec::new(),
            })
            .collect();
        for (i, e) in entries.into_iter().enumerate() {
            if let Entry::Poly { poly, .. } = e {
                surfaces[resolved.owner[i] as usize].polygons.push(poly);
            }
        }
        for (slot, poly) in resolved.extra {
            surfaces[slot as usize].polygons.push(poly);
        }
        let _ = &resolved.flip;
        let mut object = CityObject {
            id,
            kind: kind.to_string(),
            parent,
            surfaces,
            lods_present: Vec::new(),
            line,
        };
        object.select_lod(self.options.lod);
        self.ensure_header();
        self.sink.object(object);
        self.emitted += 1;
    }
}
