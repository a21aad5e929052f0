//! CityJSON appearance: which theme applies, and the materials and texture
//! images handed to the sink, each registered once on first use.
//!
//! A document has one `appearance`; a CityJSONSeq feature may bring its own
//! (its indices are local to the feature), so materials are shared by value
//! and textures by URI across features. Texture URIs go through
//! [`InputContext::resolve_texture`]: a refused one is never read.

use std::collections::HashMap;

use super::schema::{AppearanceJson, MaterialJson};
use crate::diagnostics::{Diagnostic, Diagnostics, Level};
use crate::input::InputContext;
use crate::model::{Material, ModelSink, Texture, TextureStatus};

/// The theme to apply and every theme seen.
#[derive(Debug, Default)]
pub(super) struct Themes {
    /// The one applied: the caller's, else the file's declared default,
    /// else the first one seen.
    pub chosen: Option<String>,
    /// All themes, in the order first seen.
    pub seen: Vec<String>,
}

impl Themes {
    /// Starts with the caller's wish, if any.
    pub fn new(wanted: Option<&str>) -> Themes {
        Themes {
            chosen: wanted.map(str::to_string),
            seen: Vec::new(),
        }
    }

    /// Takes a file's declared default theme, unless the caller chose one
    /// or a geometry already used another.
    pub fn prefer(&mut self, default: Option<&str>) {
        if self.chosen.is_none() {
            self.chosen = default.map(str::to_string);
        }
    }

    /// Notes a theme a geometry uses.
    pub fn observe(&mut self, theme: &str) {
        if !self.seen.iter().any(|t| t == theme) {
            self.seen.push(theme.to_string());
        }
        if self.chosen.is_none() {
            self.chosen = Some(theme.to_string());
        }
    }
}

/// One `appearance` member, its indices resolved lazily into sink indices.
#[derive(Default)]
pub(super) struct Appearance {
    materials: Vec<MaterialJson>,
    textures: Vec<String>,
    /// Texture coordinates.
    pub uv: Vec<[f32; 2]>,
    material_ids: Vec<Option<u32>>,
    texture_ids: Vec<Option<u32>>,
    /// The theme the member declares as default (texture before material).
    pub default_theme: Option<String>,
}

impl Appearance {
    /// Takes over a parsed `appearance` member.
    pub fn new(json: AppearanceJson) -> Appearance {
        let materials = json.materials.unwrap_or_default();
        let textures: Vec<String> = json
            .textures
            .unwrap_or_default()
            .into_iter()
            .map(|t| t.image.into_owned())
            .collect();
        // uv are texture-space values in 0..1, not coordinates: f32 is their
        // storage precision in every output format.
        let uv = json
            .vertices_texture
            .unwrap_or_default()
            .into_iter()
            .map(|[u, v]| [u as f32, v as f32])
            .collect();
        let default_theme = json
            .default_theme_texture
            .or(json.default_theme_material)
            .map(|t| t.into_owned());
        Appearance {
            default_theme,
            material_ids: vec![None; materials.len()],
            texture_ids: vec![None; textures.len()],
            materials,
            textures,
            uv,
        }
    }

    /// True when there is nothing to apply.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty() && self.textures.is_empty()
    }

    /// The sink index of material `i`; `None` when there is no such material.
    pub fn material(
        &mut self,
        i: u32,
        theme: &str,
        registry: &mut Registry,
        sink: &mut dyn ModelSink,
    ) -> Option<u32> {
        let slot = self.material_ids.get_mut(i as usize)?;
        if let Some(id) = *slot {
            return Some(id);
        }
        let m = &self.materials[i as usize];
        let c = m.diffuse_color.unwrap_or([0.8, 0.8, 0.8]);
        let unit = |x: f64| {
            if x.is_finite() {
                x.clamp(0.0, 1.0) as f32
            } else {
                0.0
            }
        };
        let material = Material {
            theme: theme.to_string(),
            diffuse: [unit(c[0]), unit(c[1]), unit(c[2])],
            transparency: unit(m.transparency.unwrap_or(0.0)),
        };
        let id = registry.material(material, sink);
        *slot = Some(id);
        Some(id)
    }

    /// The sink index of texture `i`; `None` when there is no such texture.
    /// A refused or missing image is still registered (its status says so)
    /// and reported once.
    pub fn texture(
        &mut self,
        i: u32,
        theme: &str,
        env: &mut Env,
        sink: &mut dyn ModelSink,
    ) -> Option<u32> {
        let slot = self.texture_ids.get_mut(i as usize)?;
        if let Some(id) = *slot {
            return Some(id);
        }
        let id = env.registry.texture(
            &self.textures[i as usize],
            theme,
            env.ctx,
            env.diagnostics,
            sink,
        );
        *slot = Some(id);
        Some(id)
    }
}

/// What registering a texture needs besides the sink.
pub(super) struct Env<'a> {
    /// Shared registry.
    pub registry: &'a mut Registry,
    /// Where textures may live.
    pub ctx: &'a InputContext,
    /// Where refused images are reported.
    pub diagnostics: &'a mut Diagnostics,
}

/// Sink indices shared by every `appearance` of one file.
#[derive(Default)]
pub(super) struct Registry {
    materials: HashMap<(String, [u32; 3], u32), u32>,
    textures: HashMap<String, u32>,
}

impl Registry {
    fn material(&mut self, m: Material, sink: &mut dyn ModelSink) -> u32 {
        let key = (
            m.theme.clone(),
            m.diffuse.map(f32::to_bits),
            m.transparency.to_bits(),
        );
        *self
            .materials
            .entry(key)
            .or_insert_with(|| sink.material(m))
    }

    fn texture(
        &mut self,
        uri: &str,
        theme: &str,
        ctx: &InputContext,
        diagnostics: &mut Diagnostics,
        sink: &mut dyn ModelSink,
    ) -> u32 {
        if let Some(&id) = self.textures.get(uri) {
            return id;
        }
        let (location, status) = ctx.resolve_texture(uri);
        let problem = match status {
            TextureStatus::Found => None,
            TextureStatus::Missing => Some((
                "texture-missing",
                format!("texture image {uri:?} does not exist"),
            )),
            TextureStatus::Refused => Some((
                "texture-refused",
                format!("texture image {uri:?} lies outside the input's folder; not read"),
            )),
        };
        if let Some((kind, message)) = problem {
            diagnostics.push(Diagnostic {
                level: Level::Warning,
                kind,
                file: ctx.file.clone(),
                line: None,
                column: None,
                object: None,
                message,
            });
        }
        let id = sink.texture(Texture {
            theme: theme.to_string(),
            uri: uri.to_string(),
            location,
            status,
        });
        self.textures.insert(uri.to_string(), id);
        id
    }
}
