//! The export model of a bake: one primitive per atlas page, look
//! (facade atlas page, repeating facade texture, material, semantic colour,
//! or the baked base-colour atlas) and surface type (`extras.skylit.surface`), materials with the light map as `occlusionTexture` (ADR 0004),
//! feature ids per vertex and one property-table row per baked city object
//! with its area-weighted mean light.

use std::collections::BTreeMap;

use glam::Vec3;
use skylit_atlas::Atlas;
use skylit_bake::lightmap::LightMaps;
use skylit_bake::vertices::VertexTriangle;
use skylit_export::{
    ExportModel, Feature, Generator, GreyImage, ImageDef, ImageMime, MaterialDef, PngDepth,
    Primitive, TextureRef, Wrap,
};
use skylit_facade::{FacadeAtlas, PolygonLook};
use skylit_read::{SurfaceType, TextureLocation, TextureStatus};
use skylit_scene::Scene;

use super::{BakeOptions, BakeSummary, LookChoice, Mode};
use crate::Error;

/// Neutral linear base colours per semantic type, for untextured surfaces.
pub fn semantic_colour(kind: SurfaceType) -> [f32; 4] {
    let srgb = |r: f32, g: f32, b: f32| {
        let lin = skylit_export::srgb::to_linear;
        [lin(r), lin(g), lin(b), 1.0]
    };
    match kind {
        SurfaceType::Roof => srgb(0.72, 0.45, 0.38),
        SurfaceType::Wall | SurfaceType::Unclassified => srgb(0.90, 0.88, 0.84),
        SurfaceType::OuterCeiling | SurfaceType::OuterFloor => srgb(0.80, 0.78, 0.74),
        SurfaceType::Door => srgb(0.45, 0.32, 0.22),
        SurfaceType::Window => srgb(0.55, 0.65, 0.75),
        SurfaceType::Terrain => srgb(0.62, 0.66, 0.52),
        SurfaceType::Traffic => srgb(0.55, 0.55, 0.55),
        SurfaceType::Water => srgb(0.45, 0.60, 0.75),
        SurfaceType::Vegetation => srgb(0.42, 0.58, 0.34),
        SurfaceType::Ground | SurfaceType::Closure | SurfaceType::Interior => srgb(0.6, 0.6, 0.6),
    }
}

/// How a triangle looks: its facade atlas page, its facade texture, its
/// material, or its semantic colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Look {
    /// Untextured surfaces of one page with the light in a base-colour atlas.
    BakedPage,
    /// A page of the facade atlas.
    FacadePage(u32),
    /// A page of the facade atlas with the light multiplied in (`--look baked`).
    BakedFacade(u32),
    /// A facade texture kept whole (repeating, or no facade atlas).
    Texture(u32),
    Material(u32),
    Semantic(SurfaceType),
}

/// The export model of a texel bake: one primitive per (page, look,
/// surface type).
pub(super) fn texel_model(
    scene: &Scene,
    atlas: &Atlas,
    maps: &LightMaps,
    options: &BakeOptions,
    beside: Option<&str>,
    summary: &mut BakeSummary,
) -> Result<ExportModel, Error> {
    let stem = beside.unwrap_or("skylit");
    // light-map pages as images, then the facade textures
    let mut images = Vec::new();
    let depth = if options.png16 {
        PngDepth::Sixteen
    } else {
        PngDepth::Eight
    };
    for (i, page) in maps.pages.iter().enumerate() {
        let image = GreyImage {
            width: page.width,
            height: page.height,
            values: &page.values,
        };
        images.push(ImageDef {
            name: format!("lightmap_{i}"),
            mime: ImageMime::Png,
            bytes: skylit_export::encode_grey_png(image, depth)?,
            uri_beside: beside.map(|stem| format!("{stem}_lightmap_{i}.png")),
        });
    }
    let facades = Facades::new(
        scene,
        options,
        beside,
        Some((atlas, maps)),
        &mut images,
        summary,
    )?;
    let colour_pages = match options.look {
        LookChoice::Occlusion => Vec::new(),
        LookChoice::Baked => colour_atlas(scene, atlas, maps, &facades, beside, &mut images)?,
    };

    // group baked triangles by page, look and surface type
    let features = FeatureTable::new(scene);
    // (the baked facade pages hold their light: no light page of their own)
    let mut groups: BTreeMap<(Option<u32>, Look, SurfaceType), Primitive> = BTreeMap::new();
    for (ti, tri) in scene.triangles.iter().enumerate() {
        let Some((page, uv_light)) = atlas.triangle_uv(ti as u32) else {
            continue;
        };
        let baked = options.look == LookChoice::Baked;
        let look = match look_of(scene, tri.polygon, &facades) {
            Look::FacadePage(p) if baked => Look::BakedFacade(p),
            textured @ (Look::Texture(_) | Look::FacadePage(_)) => textured,
            _ if baked => Look::BakedPage,
            other => other,
        };
        let light_page = (!matches!(look, Look::BakedFacade(_))).then_some(page);
        let kind = scene.surface_of(tri).kind;
        let prim = groups.entry((light_page, look, kind)).or_default();
        let corners = std::array::from_fn(|k| Corner {
            p: tri.p[k],
            uv_texture: scene.uvs[ti][k],
            uv_light: light_page.map(|_| uv_light[k]),
            ao: None,
        });
        push_triangle(
            scene,
            &features,
            &facades,
            prim,
            tri.polygon,
            look,
            &corners,
        );
    }
    let groups = groups
        .into_iter()
        .map(|((page, look, kind), prim)| (look, page, kind, prim));
    let sky_view = texel_sky_view(scene, atlas, maps, &features);
    let parts = Parts {
        groups,
        images,
        looks: Looks {
            facades: &facades,
            colour_pages: &colour_pages,
        },
        features: &features,
        sky_view: &sky_view,
    };
    Ok(finish_model(scene, options, stem, parts, summary))
}

/// Base-colour atlas pages for `--look baked`: per covered texel of an
/// untextured chart, its base colour times the light; dilated like the
/// light maps; sRGB-encoded as glTF wants base colours. Returns the image
/// index of each page.
fn colour_atlas(
    scene: &Scene,
    atlas: &Atlas,
    maps: &LightMaps,
    facades: &Facades,
    beside: Option<&str>,
    images: &mut Vec<ImageDef>,
) -> Result<Vec<u32>, Error> {
    let mut indices = Vec::new();
    for (pi, page) in maps.pages.iter().enumerate() {
        let n = page.values.len();
        let mut channels = [vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]];
        for chart in atlas.charts_on_page(pi as u32) {
            let c = &atlas.charts[chart as usize];
            let Some(&first) = c.triangles.first() else {
                continue;
            };
            let polygon = scene.triangles[first as usize].polygon;
            let colour = match look_of(scene, polygon, facades) {
                Look::Texture(_) | Look::FacadePage(_) | Look::BakedFacade(_) | Look::BakedPage => {
                    continue
                }
                Look::Material(m) => scene.materials[m as usize].diffuse,
                Look::Semantic(kind) => {
                    let [r, g, b, _] = semantic_colour(kind);
                    [r, g, b]
                }
            };
            atlas.for_each_covered_texel(scene, chart, |t| {
                let i = (t.y * page.width + t.x) as usize;
                for (ch, col) in channels.iter_mut().zip(colour) {
                    ch[i] = col * page.values[i];
                }
            });
        }
        for ch in &mut channels {
            atlas.dilate_page(scene, pi as u32, ch);
        }
        let rgb: Vec<[f32; 3]> = (0..n)
            .map(|i| [channels[0][i], channels[1][i], channels[2][i]])
            .collect();
        indices.push(images.len() as u32);
        images.push(ImageDef {
            name: format!("basecolor_{pi}"),
            mime: ImageMime::Png,
            bytes: skylit_export::encode_srgb_png(page.width, page.height, &rgb)?,
            uri_beside: beside.map(|stem| format!("{stem}_basecolor_{pi}.png")),
        });
    }
    Ok(indices)
}

/// The export model of a vertex bake: one primitive per look and surface
/// type, AO as vertex colour.
pub(super) fn vertex_model(
    scene: &Scene,
    triangles: &[VertexTriangle],
    options: &BakeOptions,
    summary: &mut BakeSummary,
) -> Result<ExportModel, Error> {
    let mut images = Vec::new();
    let facades = Facades::new(scene, options, None, None, &mut images, summary)?;
    let features = FeatureTable::new(scene);
    let mut sky_view = SkyViewSums::new(&features);
    let mut groups: BTreeMap<(Look, SurfaceType), Primitive> = BTreeMap::new();
    for vt in triangles {
        let tri = &scene.triangles[vt.source as usize];
        let look = look_of(scene, tri.polygon, &facades);
        let prim = groups
            .entry((look, scene.surface_of(tri).kind))
            .or_default();
        // texture coordinates of subdivided corners by barycentric interpolation
        let uv_src = scene.uvs[vt.source as usize];
        let corners = std::array::from_fn(|k| {
            let w = barycentric(&tri.p, vt.p[k]);
            let uv =
                [0, 1].map(|c| w[0] * uv_src[0][c] + w[1] * uv_src[1][c] + w[2] * uv_src[2][c]);
            Corner {
                p: vt.p[k],
                uv_texture: uv,
                uv_light: None,
                ao: Some(vt.ao[k]),
            }
        });
        push_triangle(
            scene,
            &features,
            &facades,
            prim,
            tri.polygon,
            look,
            &corners,
        );
        let object = scene.surfaces[scene.polygons[tri.polygon as usize].surface as usize].object;
        sky_view.add(
            object,
            triangle_area(&vt.p),
            vt.ao.iter().sum::<f32>() / 3.0,
        );
    }
    let groups = groups
        .into_iter()
        .map(|((look, kind), prim)| (look, None, kind, prim));
    let sky_view = sky_view.means();
    let parts = Parts {
        groups,
        images,
        looks: Looks {
            facades: &facades,
            colour_pages: &[],
        },
        features: &features,
        sky_view: &sky_view,
    };
    Ok(finish_model(scene, options, "skylit", parts, summary))
}

/// One triangle corner on its way into a primitive.
struct Corner {
    p: Vec3,
    uv_texture: [f32; 2],
    uv_light: Option<[f32; 2]>,
    ao: Option<f32>,
}

/// Appends one triangle to `prim`: texture coordinates on TEXCOORD_0 for
/// textured looks (light map then on TEXCOORD_1), else the light map on
/// TEXCOORD_0; AO as vertex colour in the vertex mode.
fn push_triangle(
    scene: &Scene,
    features: &FeatureTable,
    facades: &Facades,
    prim: &mut Primitive,
    polygon_index: u32,
    look: Look,
    corners: &[Corner; 3],
) {
    let polygon = &scene.polygons[polygon_index as usize];
    let object = scene.surfaces[polygon.surface as usize].object;
    let base = prim.positions_local.len() as u32;
    for c in corners {
        prim.positions_local.push(c.p.to_array());
        prim.normals_local.push(polygon.normal.to_array());
        if let Look::Texture(_) | Look::FacadePage(_) | Look::BakedFacade(_) = look {
            // CityGML and CityJSON put v = 0 at the image's bottom; glTF at the top.
            let uv = match facades.atlas.as_ref() {
                Some(a) if matches!(look, Look::FacadePage(_) | Look::BakedFacade(_)) => a
                    .map_uv(polygon_index, c.uv_texture)
                    .map_or([0.0; 2], |(_, uv)| uv),
                _ => [c.uv_texture[0], 1.0 - c.uv_texture[1]],
            };
            prim.uv0.get_or_insert_with(Vec::new).push(uv);
            if let Some(l) = c.uv_light {
                prim.uv1.get_or_insert_with(Vec::new).push(l);
            }
        } else if let Some(l) = c.uv_light {
            prim.uv0.get_or_insert_with(Vec::new).push(l);
        }
        if let Some(a) = c.ao {
            prim.colors
                .get_or_insert_with(Vec::new)
                .push([a, a, a, 1.0]);
        }
        prim.feature_ids
            .get_or_insert_with(Vec::new)
            .push(features.of(object));
    }
    prim.indices.extend([base, base + 1, base + 2]);
}

/// Barycentric weights of `q` (on the triangle's plane) in triangle `p`.
fn barycentric(p: &[Vec3; 3], q: Vec3) -> [f32; 3] {
    let (e0, e1, e2) = (p[1] - p[0], p[2] - p[0], q - p[0]);
    let (d00, d01, d11) = (e0.dot(e0), e0.dot(e1), e1.dot(e1));
    let (d20, d21) = (e2.dot(e0), e2.dot(e1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() < f32::MIN_POSITIVE {
        return [1.0, 0.0, 0.0];
    }
    let v = (d11 * d20 - d01 * d21) / den;
    let w = (d00 * d21 - d01 * d20) / den;
    [1.0 - v - w, v, w]
}

/// How a polygon looks: its facade atlas page or its facade texture when
/// the image could be loaded, else its material, else its semantic colour.
fn look_of(scene: &Scene, polygon: u32, facades: &Facades) -> Look {
    let atlas_look = facades.atlas.as_ref().map(|a| a.look(polygon));
    let p = &scene.polygons[polygon as usize];
    let texture = match atlas_look {
        Some(PolygonLook::Atlas(r)) => {
            let page = facades
                .atlas
                .as_ref()
                .map_or(0, |a| a.regions[r as usize].page);
            return Look::FacadePage(page);
        }
        Some(PolygonLook::Repeating(t)) => Some(t),
        Some(PolygonLook::Untextured) => None,
        None => p.texture,
    };
    match (
        texture.filter(|t| facades.texture_image.contains_key(t)),
        p.material,
    ) {
        (Some(t), _) => Look::Texture(t),
        (None, Some(m)) => Look::Material(m),
        (None, None) => Look::Semantic(scene.surfaces[p.surface as usize].kind),
    }
}

/// The facade images of a model: the facade atlas's pages (when the bake
/// asks for one) and the source images kept whole (repeating textures, or
/// every texture without an atlas).
struct Facades {
    atlas: Option<FacadeAtlas>,
    /// Image index per atlas page.
    page_image: Vec<u32>,
    /// Scene texture index → image index of textures kept whole.
    texture_image: BTreeMap<u32, u32>,
}

impl Facades {
    /// Lays out the facade atlas and paints its pages one at a time (each
    /// encoded as PNG before the next is painted), or copies the source
    /// images; problems become warnings. With `light` (a texel bake) the
    /// pages fill in the light atlas's chart order, so that colour pages
    /// follow light pages (ADR 0015); with `--look baked` besides, every
    /// polygon gets texels of its own, repeating textures are unrolled (a
    /// repeated texel is lit differently at each repetition), and each
    /// page is multiplied by the light maps' light.
    fn new(
        scene: &Scene,
        options: &BakeOptions,
        beside: Option<&str>,
        light: Option<(&Atlas, &LightMaps)>,
        images: &mut Vec<ImageDef>,
        summary: &mut BakeSummary,
    ) -> Result<Facades, Error> {
        let Some(mut facade_options) = options.facade else {
            let texture_image = facade_images(scene, |_| true, images, summary);
            return Ok(Facades {
                atlas: None,
                page_image: Vec::new(),
                texture_image,
            });
        };
        let baked = light.filter(|_| options.look == LookChoice::Baked);
        if baked.is_some() {
            facade_options.unique_texels = true;
            facade_options.unroll_limit = f32::INFINITY;
        }
        let start = std::time::Instant::now();
        let atlas = match light {
            Some((light_atlas, _)) => {
                // each polygon's rank: the light page and chart of its
                // first baked triangle
                let rank: Vec<(u32, u32)> = scene
                    .polygons
                    .iter()
                    .map(|p| {
                        p.triangles
                            .clone()
                            .find_map(|t| light_atlas.chart_of(t))
                            .map_or((u32::MAX, u32::MAX), |c| {
                                (light_atlas.charts[c as usize].page, c)
                            })
                    })
                    .collect();
                FacadeAtlas::build_in_order(scene, &facade_options, &rank)?
            }
            None => FacadeAtlas::build(scene, &facade_options)?,
        };
        summary.warnings.extend(atlas.problems.iter().cloned());
        let mut page_image = Vec::with_capacity(atlas.pages.len());
        for page in 0..atlas.pages.len() as u32 {
            let (mut pixels, problems) = atlas.paint_page(scene, page);
            summary.warnings.extend(problems);
            if let Some((light_atlas, maps)) = baked {
                let at = |t: u32, w: [f64; 3]| light_at(light_atlas, maps, t, w);
                atlas.bake_light(scene, page, &mut pixels, &at);
            }
            let (bytes, mime, ext) = match facade_options.jpeg_quality {
                Some(q) => (
                    skylit_facade::decode::encode_jpeg(&pixels, q),
                    ImageMime::Jpeg,
                    "jpg",
                ),
                None => (
                    skylit_facade::decode::encode_png(&pixels),
                    ImageMime::Png,
                    "png",
                ),
            };
            let bytes = bytes
                .map_err(|what| Error::Facade(skylit_facade::FacadeError::Encode { page, what }))?;
            page_image.push(images.len() as u32);
            images.push(ImageDef {
                name: format!("facade_{page}"),
                mime,
                bytes,
                uri_beside: beside.map(|stem| format!("{stem}_facade_{page}.{ext}")),
            });
        }
        let mut repeating = vec![false; scene.textures.len()];
        for look in &atlas.polygons {
            if let PolygonLook::Repeating(t) = *look {
                repeating[t as usize] = true;
            }
        }
        let texture_image = facade_images(scene, |t| repeating[t as usize], images, summary);
        let st = atlas.stats;
        summary.facade =
            (st.images + st.broken_images > 0).then(|| super::summary::FacadeSummary {
                images: st.images,
                broken_images: st.broken_images,
                source_texels: st.source_texels,
                polygons: st.polygons,
                regions: atlas.regions.len(),
                pages: atlas.pages.iter().map(|p| [p.width, p.height]).collect(),
                occupancy: st.occupancy(),
                shrunk_regions: st.shrunk_regions,
                repeating_polygons: st.repeating_polygons,
                repeating_images: texture_image.len(),
                seconds: start.elapsed().as_secs_f64(),
            });
        Ok(Facades {
            atlas: Some(atlas),
            page_image,
            texture_image,
        })
    }
}

/// The light of the light maps at barycentric point `w` of scene triangle
/// `triangle`: bilinear between texel centres, clamped at the page's edge,
/// as a viewer samples the occlusion texture; 1 for triangles not baked.
pub(crate) fn light_at(atlas: &Atlas, maps: &LightMaps, triangle: u32, w: [f64; 3]) -> f32 {
    let Some((page, uv)) = atlas.triangle_uv(triangle) else {
        return 1.0;
    };
    let Some(page) = maps.pages.get(page as usize) else {
        return 1.0;
    };
    let at = |c: usize| {
        w[0] * f64::from(uv[0][c]) + w[1] * f64::from(uv[1][c]) + w[2] * f64::from(uv[2][c])
    };
    let (x, y) = (
        at(0) * f64::from(page.width) - 0.5,
        at(1) * f64::from(page.height) - 0.5,
    );
    let (x0, y0) = (x.floor(), y.floor());
    let (ax, ay) = ((x - x0) as f32, (y - y0) as f32);
    let texel = |x: f64, y: f64| {
        let x = x.clamp(0.0, f64::from(page.width) - 1.0) as usize;
        let y = y.clamp(0.0, f64::from(page.height) - 1.0) as usize;
        page.values[y * page.width as usize + x]
    };
    let top = texel(x0, y0) + (texel(x0 + 1.0, y0) - texel(x0, y0)) * ax;
    let bottom = texel(x0, y0 + 1.0) + (texel(x0 + 1.0, y0 + 1.0) - texel(x0, y0 + 1.0)) * ax;
    top + (bottom - top) * ay
}

/// Copies the facade textures that exist and `keep` into `images`;
/// returns scene texture index → image index.
fn facade_images(
    scene: &Scene,
    keep: impl Fn(u32) -> bool,
    images: &mut Vec<ImageDef>,
    summary: &mut BakeSummary,
) -> BTreeMap<u32, u32> {
    let mut texture_image = BTreeMap::new();
    for (ti, tex) in scene.textures.iter().enumerate() {
        if !keep(ti as u32) {
            continue;
        }
        let Some(location) = tex
            .location
            .as_ref()
            .filter(|_| tex.status == TextureStatus::Found)
        else {
            continue;
        };
        match load_texture(location) {
            Ok((bytes, mime)) => {
                texture_image.insert(ti as u32, images.len() as u32);
                images.push(ImageDef {
                    name: tex.uri.clone(),
                    mime,
                    bytes,
                    uri_beside: None,
                });
            }
            Err(what) => summary
                .warnings
                .push(format!("texture {}: {what}; drawn without it", tex.uri)),
        }
    }
    texture_image
}

/// The images that looks refer to.
struct Looks<'a> {
    /// The facade atlas pages and the textures kept whole.
    facades: &'a Facades,
    /// Per atlas page, the image index of its base-colour atlas (`--look baked`).
    colour_pages: &'a [u32],
}

/// What a model is assembled from: the primitives grouped by look and
/// surface type (with their light-map page), the images, and the rows of
/// the property table.
struct Parts<'a, G> {
    groups: G,
    images: Vec<ImageDef>,
    looks: Looks<'a>,
    features: &'a FeatureTable,
    sky_view: &'a [Option<f32>],
}

/// Materials for the groups, features and the georeference: the model.
fn finish_model<G>(
    scene: &Scene,
    options: &BakeOptions,
    stem: &str,
    parts: Parts<'_, G>,
    summary: &BakeSummary,
) -> ExportModel
where
    G: Iterator<Item = (Look, Option<u32>, SurfaceType, Primitive)>,
{
    let Parts {
        groups,
        images,
        looks,
        features,
        sky_view,
    } = parts;
    let looks = &looks;
    let mut materials = Vec::new();
    let mut material_of: BTreeMap<(Look, Option<u32>), u32> = BTreeMap::new();
    let mut primitives = Vec::new();
    for (look, light, kind, mut prim) in groups {
        // the surface type goes into the data; groups that differ only by it share a material
        prim.surface = Some(kind.name().to_string());
        if let Some(&m) = material_of.get(&(look, light)) {
            prim.material = m;
            primitives.push(prim);
            continue;
        }
        let page = light.map_or(String::new(), |p| format!("_page_{p}"));
        let material = match look {
            // light in the base colour: no occlusion, or viewers darken twice
            Look::BakedPage => {
                let image = looks.colour_pages[light.unwrap_or_default() as usize];
                let mut m = MaterialDef::untextured(&format!("baked{page}"), [1.0; 4], None);
                m.base_color_texture = Some(TextureRef::color(image, 0));
                m
            }
            Look::FacadePage(p) => {
                let image = looks.facades.page_image[p as usize];
                let mut m = MaterialDef::textured(&format!("facade_{p}{page}"), image, light);
                // atlas pages are clamped: nothing beyond their edges belongs to them
                if let Some(t) = m.base_color_texture.as_mut() {
                    t.wrap = Wrap::ClampToEdge;
                }
                m
            }
            // the light is in the page: no occlusion, or viewers darken twice
            Look::BakedFacade(p) => {
                let image = looks.facades.page_image[p as usize];
                let mut m = MaterialDef::textured(&format!("baked_facade_{p}"), image, None);
                if let Some(t) = m.base_color_texture.as_mut() {
                    t.wrap = Wrap::ClampToEdge;
                }
                m
            }
            Look::Texture(t) => {
                let image = looks.facades.texture_image[&t];
                MaterialDef::textured(&format!("texture_{t}{page}"), image, light)
            }
            Look::Material(m) => {
                let mat = &scene.materials[m as usize];
                let [r, g, b] = mat.diffuse;
                let colour = [r, g, b, 1.0 - mat.transparency];
                MaterialDef::untextured(&format!("material_{m}{page}"), colour, light)
            }
            Look::Semantic(kind) => MaterialDef::untextured(
                &format!("{}{page}", kind.name()),
                semantic_colour(kind),
                light,
            ),
        };
        prim.material = materials.len() as u32;
        material_of.insert((look, light), prim.material);
        materials.push(material);
        primitives.push(prim);
    }
    let features = features
        .objects
        .iter()
        .zip(sky_view)
        .map(|(&o, &sky_view)| Feature {
            id: scene.objects[o as usize].id.clone(),
            kind: scene.objects[o as usize].kind.clone(),
            sky_view,
        })
        .collect();
    let mut info = BTreeMap::new();
    info.insert("sky".into(), serde_json::json!(summary.sky));
    info.insert("look".into(), serde_json::json!(options.look.name()));
    info.insert("rays".into(), serde_json::json!(options.ao.sampling.rays()));
    info.insert("sampling".into(), serde_json::json!(summary.sampling));
    info.insert("mode".into(), serde_json::json!(options.mode.name()));
    if options.mode == Mode::Texels {
        info.insert(
            "texel_size_m".into(),
            serde_json::json!(summary.texel_size_m),
        );
    }
    info.insert(
        "occlusion".into(),
        serde_json::json!(options.occlusion.name()),
    );
    ExportModel {
        name: stem.to_string(),
        origin: scene.frame.origin.to_array(),
        crs_name: scene.frame.crs.name.clone(),
        epsg: scene.frame.crs.epsg,
        primitives,
        materials,
        images,
        features,
        generator: Generator {
            name: "skylit".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        },
        info,
    }
}

/// The city objects a model writes: every object that is not
/// occluder-only, in scene order, and each one's row in the property table.
pub(super) struct FeatureTable {
    /// Scene object index per row.
    objects: Vec<u32>,
    /// Row per scene object; `u32::MAX` for occluder-only ones.
    row: Vec<u32>,
}

impl FeatureTable {
    fn new(scene: &Scene) -> FeatureTable {
        let mut objects = Vec::new();
        let row = scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                if o.occluder_only {
                    u32::MAX
                } else {
                    objects.push(i as u32);
                    objects.len() as u32 - 1
                }
            })
            .collect();
        FeatureTable { objects, row }
    }

    /// The row of a baked object.
    fn of(&self, object: u32) -> u32 {
        self.row[object as usize]
    }
}

/// Area-weighted sums of the light per feature row.
struct SkyViewSums<'a> {
    features: &'a FeatureTable,
    sums: Vec<(f64, f64)>,
}

impl<'a> SkyViewSums<'a> {
    fn new(features: &'a FeatureTable) -> SkyViewSums<'a> {
        SkyViewSums {
            features,
            sums: vec![(0.0, 0.0); features.objects.len()],
        }
    }

    /// Adds `area` m² lit with mean light `value` to scene object `object`.
    fn add(&mut self, object: u32, area: f64, value: f32) {
        let row = self.features.of(object);
        if let Some(s) = self.sums.get_mut(row as usize) {
            if area > 0.0 && value.is_finite() {
                s.0 += area * f64::from(value);
                s.1 += area;
            }
        }
    }

    /// Per row, the area-weighted mean; `None` for objects without lit area.
    fn means(&self) -> Vec<Option<f32>> {
        self.sums
            .iter()
            .map(|&(v, a)| (a > 0.0).then(|| (v / a) as f32))
            .collect()
    }
}

/// Per feature row, the area-weighted mean light of its baked charts: each
/// chart's mean over its covered texels, weighted by the chart's area.
fn texel_sky_view(
    scene: &Scene,
    atlas: &Atlas,
    maps: &LightMaps,
    features: &FeatureTable,
) -> Vec<Option<f32>> {
    let mut sums = SkyViewSums::new(features);
    for (ci, chart) in atlas.charts.iter().enumerate() {
        let Some(&first) = chart.triangles.first() else {
            continue;
        };
        let Some(page) = maps.pages.get(chart.page as usize) else {
            continue;
        };
        let (mut sum, mut count) = (0.0f64, 0u64);
        atlas.for_each_covered_texel(scene, ci as u32, |t| {
            sum += f64::from(page.values[(t.y * page.width + t.x) as usize]);
            count += 1;
        });
        if count == 0 {
            continue;
        }
        let area: f64 = chart
            .triangles
            .iter()
            .map(|&t| triangle_area(&scene.triangles[t as usize].p))
            .sum();
        let object = scene.surface_of(&scene.triangles[first as usize]).object;
        sums.add(object, area, (sum / count as f64) as f32);
    }
    sums.means()
}

/// Area of a triangle, m².
fn triangle_area(p: &[Vec3; 3]) -> f64 {
    f64::from((p[1] - p[0]).cross(p[2] - p[0]).length()) * 0.5
}

/// Reads an accepted texture image (from disk or the input's zip archive)
/// and checks that it decodes: a broken file copied into the GLB would
/// make it invalid.
fn load_texture(location: &TextureLocation) -> Result<(Vec<u8>, ImageMime), String> {
    let bytes = skylit_read::input::read_texture_bytes(location).map_err(|e| e.to_string())?;
    let mime = [ImageMime::Png, ImageMime::Jpeg]
        .into_iter()
        .find(|m| m.matches(&bytes))
        .ok_or_else(|| "not a PNG or JPEG image".to_string())?;
    skylit_facade::decode::decode(&bytes)?;
    Ok((bytes, mime))
}
