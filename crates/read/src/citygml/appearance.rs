//! Appearances (CityGML 1.0 / 2.0 `app:appearanceMember` and
//! `app:appearance`, 3.0 `appearance` with `TextureAssociation`): of one
//! theme, X3DMaterial colours and ParameterizedTexture images with
//! TexCoordList coordinates or a TexCoordGen world-to-texture matrix.
//! GeoreferencedTexture is skipped with a count.
//!
//! Appearance may come before its targets (kept until the target polygon is
//! read) or after them (handed on as [`LateAppearance`]); to tell the two
//! apart the reader keeps hashes of the ids it has handed on, but only in
//! files that have appearances at all.

use std::collections::{HashMap, HashSet};

use quick_xml::events::BytesStart;

use super::numbers::parse_numbers;
use super::object::{Entry, ObjectBuild};
use super::prescan::id_hash;
use super::reader::{shorten, Frame, Parser, Role};
use crate::diagnostics::{Diagnostic, Level};
use crate::model::{LateAppearance, Material, Polygon, Ring, Texture, TextureStatus};

/// Elements inside an appearance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum AppRole {
    Appearance,
    Theme,
    Member,
    Material,
    Diffuse,
    Transparency,
    MaterialTarget,
    Texture,
    ImageUri,
    /// 3.0 `textureParameterization` of a ParameterizedTexture.
    TexParam,
    /// A target: 2.0 `target uri=…`, 3.0 `TextureAssociation`.
    TexTarget,
    TexCoordList,
    TexCoords,
    /// 3.0 `target` whose URI is its text (the schema's anyURI).
    TargetUri,
    /// 3.0 `ring` whose URI is its text.
    RingUri,
    TexGen,
    WorldToTexture,
}

/// Appearance data for a target that was not read yet.
#[derive(Debug, Clone)]
enum Pending {
    Material(u32),
    /// Coordinates for one ring.
    RingUv {
        texture: u32,
        uv: Vec<[f32; 2]>,
    },
    /// A world-to-texture matrix (3 rows of 4) for a polygon or surface.
    TexGen {
        texture: u32,
        matrix: [f64; 12],
    },
}

/// The material being read.
#[derive(Debug, Default)]
struct MaterialBuild {
    diffuse: Option<[f32; 3]>,
    transparency: f32,
    targets: Vec<String>,
}

/// The texture being read.
#[derive(Debug, Default)]
struct TextureBuild {
    index: Option<u32>,
    /// The polygon (or surface) the coordinates are for.
    target: Option<String>,
    /// 2.0: the ring of the coordinates being read.
    ring: Option<String>,
    /// 3.0: coordinates waiting for their `ring` elements, in order (the
    /// schema puts every `textureCoordinates` before the `ring`s).
    coords: std::collections::VecDeque<Vec<[f32; 2]>>,
}

/// Appearance state of one read.
#[derive(Debug)]
pub(crate) struct AppState {
    /// The theme the caller asked for.
    wanted: Option<String>,
    /// The theme in use (the wanted one, or the first seen).
    chosen: Option<String>,
    /// Every theme seen, in order.
    pub themes: Vec<String>,
    /// (image URI, theme) → texture index.
    textures: HashMap<(String, String), u32>,
    /// Target id → data waiting for it.
    pending: HashMap<String, Vec<Pending>>,
    /// Hashes of ids already handed on; `None` when the file has no appearance.
    emitted: Option<HashSet<u64>>,
    theme: Option<String>,
    decided: bool,
    material: MaterialBuild,
    texture: TextureBuild,
}

impl AppState {
    pub fn new(wanted: Option<String>, track: bool) -> Self {
        AppState {
            wanted,
            chosen: None,
            themes: Vec::new(),
            textures: HashMap::new(),
            pending: HashMap::new(),
            emitted: track.then(HashSet::new),
            theme: None,
            decided: false,
            material: MaterialBuild::default(),
            texture: TextureBuild::default(),
        }
    }

    /// Whether appearance data after an object can still reach it (the file
    /// mentions appearances): only then are late appearances handed on.
    pub fn tracks_late(&self) -> bool {
        self.emitted.is_some()
    }

    fn theme_name(&self) -> String {
        self.theme.clone().unwrap_or_default()
    }
}

impl Parser<'_> {
    pub(super) fn start_appearance(&mut self, frame: &mut Frame) -> bool {
        frame.role = Role::App(AppRole::Appearance);
        self.app.theme = None;
        self.app.decided = false;
        true
    }

    /// A child element of an appearance element. Returns false when skipped.
    pub(super) fn start_appearance_child(
        &mut self,
        parent: AppRole,
        local: &str,
        e: &BytesStart,
        frame: &mut Frame,
    ) -> bool {
        use AppRole as A;
        let role = match (parent, local) {
            (A::Appearance, "theme") => A::Theme,
            (A::Appearance, "surfaceDataMember" | "surfaceData") => {
                if !self.decide_theme() {
                    self.skip_subtree();
                    return false;
                }
                A::Member
            }
            (A::Member, "X3DMaterial") => {
                self.app.material = MaterialBuild::default();
                A::Material
            }
            (A::Member, "ParameterizedTexture") => {
                self.app.texture = TextureBuild::default();
                A::Texture
            }
            (A::Member, "GeoreferencedTexture") => {
                self.skip_count(
                    "georeferenced-texture-skipped",
                    "GeoreferencedTexture is not read".into(),
                );
                self.skip_subtree();
                return false;
            }
            (A::Material, "diffuseColor") => A::Diffuse,
            (A::Material, "transparency") => A::Transparency,
            (A::Material, "target") => {
                let a = self.attrs_with_srs(e);
                if let Some(href) = a.href {
                    self.app.material.targets.push(strip_hash(&href));
                }
                A::MaterialTarget
            }
            (A::Texture, "imageURI") => A::ImageUri,
            (A::Texture, "target") => {
                // 2.0: <target uri="#polygon"> holding the parameterization
                let a = self.attrs_with_srs(e);
                self.app.texture.target = a.uri.or(a.href).map(|u| strip_hash(&u));
                A::TexTarget
            }
            (A::Texture, "textureParameterization") => A::TexParam,
            (A::TexParam, "TextureAssociation") => A::TexTarget,
            (A::TexTarget, "target") => {
                // 3.0: <target>#polygon</target> (or xlink:href="#polygon")
                let a = self.attrs_with_srs(e);
                if let Some(t) = a.href.or(a.uri) {
                    self.app.texture.target = Some(strip_hash(&t));
                    self.skip_subtree();
                    return false;
                }
                A::TargetUri
            }
            (A::TexTarget, "textureParameterization") => A::TexTarget,
            (A::TexTarget, "TexCoordList") => A::TexCoordList,
            (A::TexTarget, "TexCoordGen") => A::TexGen,
            (A::TexCoordList, "textureCoordinates") => {
                let a = self.attrs_with_srs(e);
                self.app.texture.ring = a.ring.map(|r| strip_hash(&r));
                A::TexCoords
            }
            (A::TexCoordList, "ring") => {
                // 3.0: the ring of the next coordinates read, as text (or xlink:href)
                let a = self.attrs_with_srs(e);
                if let Some(ring) = a.href {
                    if let Some(uv) = self.app.texture.coords.pop_front() {
                        self.texcoords_for(strip_hash(&ring), uv);
                    }
                    self.skip_subtree();
                    return false;
                }
                A::RingUri
            }
            (A::TexGen, "worldToTexture") => A::WorldToTexture,
            _ => {
                self.skip_subtree();
                return false;
            }
        };
        frame.role = Role::App(role);
        if matches!(
            role,
            A::Theme
                | A::Diffuse
                | A::Transparency
                | A::MaterialTarget
                | A::ImageUri
                | A::TexCoords
                | A::TargetUri
                | A::RingUri
                | A::WorldToTexture
        ) {
            self.start_text();
        }
        true
    }

    /// Whether this appearance's theme is the one in use; records the theme.
    fn decide_theme(&mut self) -> bool {
        let theme = self.app.theme_name();
        if !self.app.decided {
            self.app.decided = true;
            if !self.app.themes.contains(&theme) {
                self.app.themes.push(theme.clone());
            }
        }
        match &self.app.wanted {
            Some(w) => *w == theme,
            None => self.app.chosen.get_or_insert_with(|| theme.clone()) == &theme,
        }
    }

    pub(super) fn end_appearance(&mut self, role: AppRole) {
        use AppRole as A;
        let text_role = matches!(
            role,
            A::Theme
                | A::Diffuse
                | A::Transparency
                | A::MaterialTarget
                | A::ImageUri
                | A::TexCoords
                | A::TargetUri
                | A::RingUri
                | A::WorldToTexture
        );
        if text_role {
            self.collecting = false;
        }
        match role {
            A::Theme => self.app.theme = Some(self.text.trim().to_string()),
            A::Diffuse => {
                let mut v = Vec::new();
                if parse_numbers(&self.text, &mut v).is_ok() && v.len() == 3 {
                    self.app.material.diffuse = Some([v[0] as f32, v[1] as f32, v[2] as f32]);
                } else {
                    self.bad_appearance("diffuseColor needs 3 numbers");
                }
            }
            A::Transparency => {
                let mut v = Vec::new();
                if parse_numbers(&self.text, &mut v).is_ok() && v.len() == 1 {
                    self.app.material.transparency = v[0].clamp(0.0, 1.0) as f32;
                } else {
                    self.bad_appearance("transparency needs one number");
                }
            }
            A::MaterialTarget => {
                let t = self.text.trim();
                if !t.is_empty() {
                    let t = strip_hash(t);
                    self.app.material.targets.push(t);
                }
            }
            A::Material => self.end_material(),
            A::ImageUri => {
                let uri = self.text.trim().to_string();
                self.app.texture.index = Some(self.register_texture(uri));
            }
            A::TexCoords => {
                let mut v = Vec::new();
                if parse_numbers(&self.text, &mut v).is_err() || v.len() % 2 != 0 {
                    self.bad_appearance("textureCoordinates need pairs of finite numbers");
                    return;
                }
                let uv: Vec<[f32; 2]> = v
                    .chunks_exact(2)
                    .map(|c| [c[0] as f32, c[1] as f32])
                    .collect();
                match self.app.texture.ring.take() {
                    Some(ring) => self.texcoords_for(ring, uv),
                    None => self.app.texture.coords.push_back(uv),
                }
            }
            A::TargetUri => {
                let t = self.text.trim();
                if !t.is_empty() {
                    self.app.texture.target = Some(strip_hash(t));
                }
            }
            A::RingUri => {
                let ring = strip_hash(self.text.trim());
                if let Some(uv) = self.app.texture.coords.pop_front() {
                    self.texcoords_for(ring, uv);
                }
            }
            A::WorldToTexture => {
                let mut v = Vec::new();
                if parse_numbers(&self.text, &mut v).is_err() || v.len() != 12 {
                    self.bad_appearance("worldToTexture needs 12 numbers");
                    return;
                }
                let (Some(texture), Some(target)) =
                    (self.app.texture.index, self.app.texture.target.clone())
                else {
                    return;
                };
                let mut matrix = [0.0; 12];
                matrix.copy_from_slice(&v);
                self.dispatch(target, None, Pending::TexGen { texture, matrix });
            }
            A::Appearance
            | A::Member
            | A::Texture
            | A::TexParam
            | A::TexTarget
            | A::TexCoordList
            | A::TexGen => {}
        }
    }

    fn bad_appearance(&mut self, message: &str) {
        self.diag(
            Level::Warning,
            "appearance-bad-value",
            self.object_id(),
            message.to_string(),
        );
    }

    fn end_material(&mut self) {
        let m = std::mem::take(&mut self.app.material);
        if m.targets.is_empty() {
            return;
        }
        self.ensure_header();
        let index = self.sink.material(Material {
            theme: self.app.theme_name(),
            diffuse: m.diffuse.unwrap_or([0.8, 0.8, 0.8]),
            transparency: m.transparency,
        });
        for t in m.targets {
            self.dispatch(t, None, Pending::Material(index));
        }
    }

    /// Registers an image once per URI and theme; refused and missing
    /// images are reported (and never read).
    fn register_texture(&mut self, uri: String) -> u32 {
        let theme = self.app.theme_name();
        if let Some(&i) = self.app.textures.get(&(uri.clone(), theme.clone())) {
            return i;
        }
        let (location, status) = self.input.ctx.resolve_texture(&uri);
        match status {
            TextureStatus::Refused => self.diag(
                Level::Warning,
                "texture-refused",
                self.object_id(),
                format!(
                    "texture '{}' would leave the input's folder; not read",
                    shorten(&uri)
                ),
            ),
            TextureStatus::Missing => self.diag(
                Level::Warning,
                "texture-missing",
                self.object_id(),
                format!("texture '{}' is not there", shorten(&uri)),
            ),
            TextureStatus::Found => {}
        }
        self.ensure_header();
        let index = self.sink.texture(Texture {
            theme: theme.clone(),
            uri: uri.clone(),
            location,
            status,
        });
        self.app.textures.insert((uri, theme), index);
        index
    }

    /// Texture coordinates for one ring of the current target polygon.
    fn texcoords_for(&mut self, ring: String, uv: Vec<[f32; 2]>) {
        let Some(texture) = self.app.texture.index else {
            return;
        };
        let polygon = self.app.texture.target.clone();
        self.dispatch(ring, polygon, Pending::RingUv { texture, uv });
    }

    /// Applies to an object handed on earlier, or waits for the target.
    fn dispatch(&mut self, target: String, polygon: Option<String>, p: Pending) {
        let late = self
            .app
            .emitted
            .as_ref()
            .is_some_and(|set| set.contains(&id_hash(&target)));
        if !late {
            self.app.pending.entry(target).or_default().push(p);
            return;
        }
        let appearance = match p {
            Pending::Material(material) => LateAppearance::Material { target, material },
            Pending::RingUv { texture, mut uv } => {
                if uv.len() > 3 && uv.first() == uv.last() {
                    uv.pop();
                }
                LateAppearance::TexCoords {
                    polygon: polygon.unwrap_or_default(),
                    ring: target,
                    texture,
                    uv,
                }
            }
            Pending::TexGen { .. } => {
                self.diag(
                    Level::Warning,
                    "texgen-late-unsupported",
                    None,
                    format!("TexCoordGen for #{target} comes after the object; not applied"),
                );
                return;
            }
        };
        self.sink.late_appearance(appearance);
    }

    /// Applies waiting appearance to the object's polygons: by thematic
    /// surface id, geometry id, polygon id and ring id.
    pub(super) fn apply_appearance(&mut self, obj: &mut ObjectBuild, owner: &[u32]) {
        if self.app.pending.is_empty() {
            return;
        }
        let mut problems: Vec<String> = Vec::new();
        // whole thematic surfaces
        for (ti, (tid, _)) in obj.thematic.iter().enumerate() {
            let Some(list) = tid.as_ref().and_then(|t| self.app.pending.remove(t)) else {
                continue;
            };
            for (i, e) in obj.entries.iter_mut().enumerate() {
                if let Entry::Poly { poly, .. } = e {
                    if obj.slots[owner[i] as usize].thematic == Some(ti as u32) {
                        apply_all(poly, &list);
                    }
                }
            }
        }
        // geometry aggregates
        for g in &obj.geoms {
            let Some(list) = self.app.pending.remove(&g.id) else {
                continue;
            };
            let end = (g.end as usize).min(obj.entries.len());
            for e in &mut obj.entries[g.start as usize..end] {
                if let Entry::Poly { poly, .. } = e {
                    apply_all(poly, &list);
                }
            }
        }
        // polygons and rings
        for e in &mut obj.entries {
            let Entry::Poly { poly, .. } = e else {
                continue;
            };
            if let Some(list) = poly.id.as_ref().and_then(|id| self.app.pending.remove(id)) {
                apply_all(poly, &list);
            }
            let mut texture = None;
            for ring in std::iter::once(&mut poly.exterior).chain(poly.interiors.iter_mut()) {
                let Some(list) = ring.id.as_ref().and_then(|id| self.app.pending.remove(id)) else {
                    continue;
                };
                for p in list {
                    if let Pending::RingUv { texture: t, uv } = p {
                        match fit_uv(ring, uv) {
                            Ok(()) => texture = Some(t),
                            Err(m) => problems.push(m),
                        }
                    }
                }
            }
            if texture.is_some() {
                poly.texture = texture;
            }
        }
        for m in problems {
            self.diag_at(
                Level::Warning,
                "texcoords-count-mismatch",
                None,
                Some(obj.id.clone()),
                m,
            );
        }
    }

    /// Remembers the ids of an object handed on, for appearance that comes later.
    pub(super) fn record_emitted(&mut self, obj: &ObjectBuild) {
        let Some(set) = self.app.emitted.as_mut() else {
            return;
        };
        for (id, _) in &obj.thematic {
            if let Some(id) = id {
                set.insert(id_hash(id));
            }
        }
        for g in &obj.geoms {
            set.insert(id_hash(&g.id));
        }
        for e in &obj.entries {
            let Entry::Poly { poly, .. } = e else {
                continue;
            };
            if let Some(id) = &poly.id {
                set.insert(id_hash(id));
            }
            for ring in std::iter::once(&poly.exterior).chain(poly.interiors.iter()) {
                if let Some(id) = &ring.id {
                    set.insert(id_hash(id));
                }
            }
        }
    }

    /// Appearance whose target never came.
    pub(super) fn report_unused_appearance(&mut self) {
        let n = self.app.pending.len() as u64;
        if n == 0 {
            return;
        }
        let first = self.app.pending.keys().min().cloned().unwrap_or_default();
        let file = self.input.ctx.file.clone();
        self.diags
            .count(Level::Warning, "appearance-target-missing", n, || {
                Diagnostic {
                    level: Level::Warning,
                    kind: "appearance-target-missing",
                    file,
                    line: None,
                    column: None,
                    object: None,
                    message: format!(
                        "appearance targets #{first} (and others), which the file does not have"
                    ),
                }
            });
        self.app.pending.clear();
    }
}

fn strip_hash(s: &str) -> String {
    s.trim().trim_start_matches('#').to_string()
}

/// Applies material and generated texture coordinates to a polygon.
fn apply_all(poly: &mut Polygon, list: &[Pending]) {
    for p in list {
        match p {
            Pending::Material(m) => poly.material = Some(*m),
            Pending::TexGen { texture, matrix } => {
                let m = matrix;
                let mut ok = true;
                for ring in std::iter::once(&mut poly.exterior).chain(poly.interiors.iter_mut()) {
                    let uv: Vec<[f32; 2]> = ring
                        .points
                        .iter()
                        .map(|p| {
                            let s = m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3];
                            let t = m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7];
                            let q = m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11];
                            let q = if q.abs() > 1e-300 {
                                q
                            } else {
                                ok = false;
                                1.0
                            };
                            [(s / q) as f32, (t / q) as f32]
                        })
                        .collect();
                    ring.uv = Some(uv);
                }
                if ok {
                    poly.texture = Some(*texture);
                }
            }
            Pending::RingUv { .. } => {}
        }
    }
}

/// Fits coordinates to a ring: one per vertex, the closing pair dropped.
fn fit_uv(ring: &mut Ring, mut uv: Vec<[f32; 2]>) -> Result<(), String> {
    let n = ring.points.len();
    if uv.len() == n + 1 && uv.first() == uv.last() {
        uv.pop();
    }
    if uv.len() != n {
        return Err(format!(
            "ring {}: {} texture coordinates for {n} vertices; not textured",
            ring.id.as_deref().unwrap_or(""),
            uv.len()
        ));
    }
    ring.uv = Some(uv);
    Ok(())
}
