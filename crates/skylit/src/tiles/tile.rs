//! One tile: its objects and halo read back from the object store into a
//! scene (the halo occluder-only), baked by [`crate::bake::bake_scene`] as
//! `skylit bake` bakes a model, then placed on the globe: every vertex goes
//! through the CRS (source → ECEF) into the east-north-up frame at the
//! tile's centre, which the tile's `transform` maps to ECEF.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::time::Instant;

use glam::{DMat3, DVec2, DVec3};
use skylit_crs::Georef;
use skylit_export::ExportModel;
use skylit_geom::geodesy::Enu;
use skylit_read::{CityObject, LateAppearance, ModelSink};
use skylit_scene::SceneBuilder;

use super::plan::{Plan, PlanTile, Span};
use super::spill::{Decoder, Record};
use crate::bake::{BakeOptions, BakeOutput};
use crate::pipeline::Loaded;
use crate::progress::Progress;
use crate::Error;

/// A baked tile, placed: its model in the tile's east-north-up frame and
/// where it lies on the globe.
#[derive(Debug)]
pub struct PlacedTile {
    /// The model: positions and normals in the tile frame (east, north, up
    /// metres at [`PlacedTile::origin`]).
    pub model: ExportModel,
    /// The tile frame's origin on the globe.
    pub origin: Enu,
    /// Bounding region of every vertex: west, south, east, north (radians),
    /// lowest and highest ellipsoidal height (metres), as 3D Tiles wants.
    pub region: [f64; 6],
    /// What the bake did.
    pub summary: crate::bake::BakeSummary,
}

/// Reads records of the object store.
pub struct Store {
    file: File,
    name: String,
}

impl Store {
    /// Opens the store of `plan`.
    pub fn open(plan: &Plan) -> Result<Store, Error> {
        let name = plan.store.display().to_string();
        let file = File::open(&plan.store).map_err(|source| Error::Io {
            file: name.clone(),
            source,
        })?;
        Ok(Store { file, name })
    }

    /// The bytes of one record.
    pub fn bytes(&mut self, span: Span) -> Result<Vec<u8>, Error> {
        let io = |source| Error::Io {
            file: self.name.clone(),
            source,
        };
        let mut buf = vec![0u8; span.len as usize];
        self.file.seek(SeekFrom::Start(span.offset)).map_err(io)?;
        self.file.read_exact(&mut buf).map_err(io)?;
        Ok(buf)
    }

    /// One decoded record.
    pub fn record(&mut self, span: Span) -> Result<Record, Error> {
        let bytes = self.bytes(span)?;
        Decoder::new(&bytes).record().map_err(|e| Error::Store {
            file: self.name.clone(),
            message: format!(
                "bytes {}..{}: {e}",
                span.offset,
                span.offset + u64::from(span.len)
            ),
        })
    }
}

/// The source coordinates of a point of the city frame (metres), at the
/// height `z_m` of the frame.
fn source_of(plan: &Plan, p_city: DVec2, z_m: f64) -> DVec3 {
    plan.frame
        .transform()
        .to_source(DVec3::new(p_city.x, p_city.y, z_m))
}

/// The tile's origin in source coordinates: the centre of its square at the
/// city frame's height, rounded as a scene origin is (whole source units,
/// or 1e-6° for geographic CRS), so that it is the same on every run.
pub fn tile_origin(plan: &Plan, tile: &PlanTile) -> DVec3 {
    let c = source_of(plan, (tile.min + tile.max) * 0.5, 0.0);
    let (origin, _) = skylit_scene::LocalFrame::choose_origin(&plan.frame.crs, None, Some(c));
    origin
}

/// Reads the tile's objects (content, then halo) into a scene in the frame
/// at [`tile_origin`].
pub fn load(plan: &Plan, tile: &PlanTile, store: &mut Store) -> Result<Option<Loaded>, Error> {
    let t = Instant::now();
    let mut builder = SceneBuilder::new().with_origin(tile_origin(plan, tile));
    let content: BTreeSet<u32> = tile.content.iter().copied().collect();
    let mut by_file: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for &i in tile.content.iter().chain(&tile.halo) {
        by_file
            .entry(plan.items[i as usize].file)
            .or_default()
            .push(i);
    }
    for (file, mut items) in by_file {
        items.sort_unstable();
        let f = &plan.files[file as usize];
        builder.begin_input(&f.path);
        if let Some(h) = &f.header {
            builder.header(h);
        }

        // decode this file's objects and the late appearances of the content
        let mut objects: Vec<(u32, CityObject)> = Vec::new();
        let mut late: Vec<LateAppearance> = Vec::new();
        let mut seen_late: BTreeSet<(u64, u32)> = BTreeSet::new();
        for &i in &items {
            let item = &plan.items[i as usize];
            match store.record(item.span)? {
                Record::Object(o) => objects.push((i, o)),
                Record::Late(_) => {
                    return Err(Error::Store {
                        file: plan.store.display().to_string(),
                        message: format!("item {i} is not an object"),
                    })
                }
            }
            if content.contains(&i) {
                for &span in &item.late {
                    // an appearance that targets several pieces is applied once
                    if seen_late.insert((span.offset, span.len)) {
                        if let Record::Late(a) = store.record(span)? {
                            late.push(a);
                        }
                    }
                }
            }
        }

        // register the materials and textures used, in the file's order
        let mut used_m = BTreeSet::new();
        let mut used_t = BTreeSet::new();
        for (i, o) in &objects {
            if !content.contains(i) {
                continue; // halo objects only occlude: no appearance needed
            }
            for p in o.surfaces.iter().flat_map(|s| &s.polygons) {
                used_m.extend(p.material);
                used_t.extend(p.texture);
            }
        }
        for a in &late {
            match a {
                LateAppearance::Material { material, .. } => used_m.insert(*material),
                LateAppearance::TexCoords { texture, .. } => used_t.insert(*texture),
            };
        }
        let mut material_map = BTreeMap::new();
        for m in used_m {
            if let Some(mat) = f.materials.get(m as usize) {
                material_map.insert(m, builder.material(mat.clone()));
            }
        }
        let mut texture_map = BTreeMap::new();
        for t in used_t {
            if let Some(tex) = f.textures.get(t as usize) {
                texture_map.insert(t, builder.texture(tex.clone()));
            }
        }

        // content first (pieces of one object merged), then the halo
        let mut merged: Vec<(bool, CityObject)> = Vec::new();
        let mut piece_slot: BTreeMap<(bool, u32), usize> = BTreeMap::new();
        for (i, mut o) in objects {
            let is_content = content.contains(&i);
            let piece_of = plan.items[i as usize].piece_of;
            if is_content {
                for p in o.surfaces.iter_mut().flat_map(|s| s.polygons.iter_mut()) {
                    p.material = p.material.and_then(|m| material_map.get(&m).copied());
                    p.texture = p.texture.and_then(|t| texture_map.get(&t).copied());
                }
            } else {
                // never written; renamed so they cannot meet content ids
                o.id = format!("halo:{}", o.id);
                o.parent = o.parent.map(|p| format!("halo:{p}"));
                for p in o.surfaces.iter_mut().flat_map(|s| s.polygons.iter_mut()) {
                    p.material = None;
                    p.texture = None;
                }
            }
            match piece_of.and_then(|s| piece_slot.get(&(is_content, s))) {
                Some(&slot) => merged[slot].1.surfaces.append(&mut o.surfaces),
                None => {
                    if let Some(s) = piece_of {
                        piece_slot.insert((is_content, s), merged.len());
                    }
                    merged.push((is_content, o));
                }
            }
        }
        merged.sort_by_key(|(c, _)| !*c);
        for (is_content, o) in merged {
            builder.set_occluder_only(!is_content);
            builder.object(o);
        }
        builder.set_occluder_only(false);
        for mut a in late {
            match &mut a {
                LateAppearance::Material { material, .. } => {
                    let Some(&m) = material_map.get(material) else {
                        continue;
                    };
                    *material = m;
                }
                LateAppearance::TexCoords { texture, .. } => {
                    let Some(&t) = texture_map.get(texture) else {
                        continue;
                    };
                    *texture = t;
                }
            }
            builder.late_appearance(a);
        }
        builder.finish();
    }
    let scene = builder.build();
    Ok(Loaded::from_scene(scene, t.elapsed().as_secs_f64()))
}

/// Bakes a loaded tile and places it on the globe.
pub fn bake(
    tile: &PlanTile,
    loaded: Loaded,
    options: &BakeOptions,
    georef: &Georef,
    progress: &dyn Progress,
) -> Result<PlacedTile, Error> {
    let origin_source = loaded.scene.frame.origin;
    let frame = loaded.scene.frame.transform();
    let BakeOutput {
        mut model, summary, ..
    } = crate::bake::bake_scene(loaded, options, None, progress)?;

    // the tile frame: east-north-up at the origin; normals turned from grid
    // axes to true ones with the grid's rotation there
    let place_err = |e: skylit_crs::CrsError| Error::Placement {
        tile: tile.key.to_string(),
        message: e.to_string(),
    };
    let here = georef.geodetic(origin_source).map_err(place_err)?;
    let enu = here.enu();
    let rotation: DMat3 = georef
        .grid_frame(origin_source)
        .map_err(place_err)?
        .grid_to_enu;
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for prim in &mut model.primitives {
        for p in &mut prim.positions_local {
            let source = frame.to_source(DVec3::new(
                f64::from(p[0]),
                f64::from(p[1]),
                f64::from(p[2]),
            ));
            let g = georef.geodetic(source).map_err(place_err)?;
            let v = DVec3::new(g.lon_deg.to_radians(), g.lat_deg.to_radians(), g.h_m);
            lo = lo.min(v);
            hi = hi.max(v);
            // metres from the tile's centre: f32 keeps a tenth of a millimetre
            *p = enu.from_ecef(g.ecef()).as_vec3().to_array();
        }
        for n in &mut prim.normals_local {
            let v = rotation * DVec3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2]));
            *n = v.as_vec3().to_array();
        }
    }
    model.name = tile.key.to_string();
    model.info.insert(
        "frame".into(),
        serde_json::json!("east-north-up at enu_origin (latitude, longitude degrees, ellipsoidal height metres); origin is its place in the source CRS"),
    );
    model.info.insert(
        "enu_origin".into(),
        serde_json::json!([here.lat_deg, here.lon_deg, here.h_m]),
    );
    model
        .info
        .insert("tile".into(), serde_json::json!(tile.key.to_string()));
    Ok(PlacedTile {
        model,
        origin: enu,
        region: [lo.x, lo.y, hi.x, hi.y, lo.z, hi.z],
        summary,
    })
}
