//! The streaming CityGML reader: CityGML 1.0, 2.0 and 3.0 with GML 3.1 /
//! 3.2 geometry, read one city object at a time.
//!
//! Covers: buildings, bridges, tunnels (with parts and installations, each
//! its own object naming its parent), relief (TINRelief as triangles;
//! mass points, breaklines and rasters skipped with a count),
//! transportation, water, vegetation, city furniture, land use and generic
//! objects; thematic boundary surfaces of 2.0 (`boundedBy`) and 3.0
//! (`boundary`, LoD in the property name); polygons, triangles and patches
//! in multi/composite surfaces, solids (exterior shell only), orientable
//! surfaces; `gml:posList`, `gml:pos`, GML 2 `gml:coordinates`;
//! `xlink:href` to geometry anywhere in the file (a polygon shared by a
//! solid and a thematic surface counts once, in the thematic surface);
//! implicit geometry (templates, also shared across objects); appearances
//! (X3DMaterial, ParameterizedTexture with TexCoordList or TexCoordGen) of
//! one theme. Leaves out: ADE content (skipped with an Info count),
//! GeoreferencedTexture, curves and points, LoD4 / 3.0 interiors are kept
//! as `SurfaceType::Interior`.
//!
//! Memory: the open object, the geometry that other objects reference (found
//! by a quick first look, [`prescan`]), appearance data waiting for objects
//! that come later, and hashes of ids already handed on when the file has
//! appearances.
//!
//! Safety: no DTD entity is ever expanded and nothing external is fetched;
//! nesting deeper than [`reader::MAX_DEPTH`] is skipped; malformed XML
//! before the first object is a [`crate::ReadError::Malformed`], afterwards
//! the broken object is dropped with an Error diagnostic and reading goes
//! on.

mod appearance;
mod geometry;
mod lines;
mod names;
mod numbers;
mod object;
mod prescan;
mod reader;

pub(crate) use reader::read_citygml;
