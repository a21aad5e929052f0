//! Analytic test scenes with the probe points of the reference checks in
//! `DESIGN.md`; [`analytic`] lists them all at one size.
//!
//! Every scene is built as a real model would be: closed, outward-facing
//! solids (RoofSurface on top, WallSurface around, GroundSurface below)
//! standing in a terrain polygon (TINRelief, `SurfaceType::Terrain`) that
//! has the building footprints as holes, streamed through [`SceneBuilder`]
//! from source coordinates. Local coordinates are metres, x east, y north,
//! z up, the terrain at z = 0, and the scene's local origin is the
//! [`Site`]'s origin, so probe points are the same for every site:
//! `Site::local()` (origin 0, a local CRS) and `Site::utm()` (EPSG:25833 at
//! x = 390000, y = 5819000, z = 35) give the same local triangles up to
//! f32 rounding.
//!
//! Probe points sit exactly on a surface; offset them along the normal
//! before tracing. The expected values are for the uniform sky
//! ([`Probe::uniform`]) and, where a closed form is known, the CIE overcast
//! sky ([`Probe::cie_overcast`]).

use std::f64::consts::{PI, TAU};

use glam::{DVec2, DVec3, Vec3};
use skylit_read::{
    CityObject, Crs, Format, Header, Lod, ModelSink, Polygon, Ring, Surface, SurfaceType,
};

use skylit_scene::{LocalFrame, Scene, SceneBuilder};

/// A point with a known ambient occlusion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    /// What it is, for test messages ("canyon floor midpoint").
    pub name: &'static str,
    /// Position in local metres, on the surface.
    pub p: Vec3,
    /// Unit normal of the surface there.
    pub n: Vec3,
    /// Expected A under the uniform sky.
    pub uniform: f64,
    /// Expected A under the CIE standard overcast sky, where known.
    pub cie_overcast: Option<f64>,
}

/// Where a synthetic scene is placed: the source CRS, and the source
/// coordinates of the local origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    /// Source CRS.
    pub crs: Crs,
    /// Source coordinates of local (0, 0, 0).
    pub origin: DVec3,
}

impl Site {
    /// A local metric CRS at origin 0: source = local coordinates.
    pub fn local() -> Site {
        Site {
            crs: Crs::parse("#local"),
            origin: DVec3::ZERO,
        }
    }

    /// ETRS89 / UTM zone 33N (EPSG:25833) at x = 390000, y = 5819000,
    /// z = 35 (Berlin): large coordinates, as in real files.
    pub fn utm() -> Site {
        Site::at(
            Crs::parse("EPSG:25833"),
            DVec3::new(390_000.0, 5_819_000.0, 35.0),
        )
    }

    /// Any CRS and origin (geographic too: the scene is then built in the
    /// ENU frame at `origin`, in latitude, longitude, height).
    pub fn at(crs: Crs, origin: DVec3) -> Site {
        Site { crs, origin }
    }

    /// Open horizontal ground: a terrain square of side `size` centred at
    /// the origin. Probe: the centre, A = 1 under every sky.
    pub fn open_ground(&self, size: f64) -> Scene {
        let h = size / 2.0;
        let ground = terrain(rect(-h, -h, h, h), vec![]);
        self.build(vec![object("ground", "TINRelief", vec![ground])])
    }

    /// A free-standing wall: a box `length` long (along x), `thickness`
    /// deep (y from 0 to `thickness`) and `height` high on open ground
    /// (terrain of side 20 × max(length, height)). Probes: the centre of the
    /// south face, A = 0.5 (uniform) and 0.396 (CIE overcast) — exact for
    /// any wall size, as nothing but the wall's own plane is there; the
    /// centre of the roof, A = 1.
    pub fn wall(&self, length: f64, height: f64, thickness: f64) -> Scene {
        let footprint = rect(-length / 2.0, 0.0, length / 2.0, thickness);
        let s = 10.0 * length.max(height);
        let ground = terrain(rect(-s, -s, s, s), vec![reversed(&footprint)]);
        self.build(vec![
            object("ground", "TINRelief", vec![ground]),
            object("wall", "Building", prism(&footprint, &[], 0.0, height)),
        ])
    }

    /// A street canyon along y: street of width `w` (x from −w/2 to w/2),
    /// two buildings of height `h` and length `len` (y from −len/2 to
    /// len/2), each max(w, h) thick, in a terrain square reaching 2 ×
    /// max(w, h) beyond them. For the infinite-canyon formulas choose
    /// `len` ≥ 20 × max(w, h): sky seen through the open ends (a w × h
    /// window at distance len/2, near the horizon) then adds about
    /// w h² / (2π (len/2)³) per end at the floor midpoint, under 0.0002.
    /// Probes: [`street_canyon_probes`].
    pub fn street_canyon(&self, w: f64, h: f64, len: f64) -> Scene {
        let t = w.max(h);
        let left = rect(-w / 2.0 - t, -len / 2.0, -w / 2.0, len / 2.0);
        let right = rect(w / 2.0, -len / 2.0, w / 2.0 + t, len / 2.0);
        let s = (len / 2.0).max(w / 2.0 + t) + 2.0 * t;
        let ground = terrain(rect(-s, -s, s, s), vec![reversed(&left), reversed(&right)]);
        self.build(vec![
            object("ground", "TINRelief", vec![ground]),
            object("canyon-west", "Building", prism(&left, &[], 0.0, h)),
            object("canyon-east", "Building", prism(&right, &[], 0.0, h)),
        ])
    }

    /// A circular well: floor disc of radius `r` at z = 0 inside a
    /// cylindrical shell of height `h` and thickness max(r/2, 1), walls
    /// approximated by `segments` flat faces (at least 8; 64 keeps the
    /// error under 0.001). The polygon's circumradius is chosen so that its
    /// area equals π r². Terrain outside, side 20 × max(r, h). Probe: the
    /// floor centre, A = r² / (r² + h²).
    pub fn circular_well(&self, r: f64, h: f64, segments: usize) -> Scene {
        let n = segments.max(8);
        let r_poly = r * (TAU / (n as f64 * (TAU / n as f64).sin())).sqrt();
        let t = (r / 2.0).max(1.0);
        let circle = |radius: f64| -> Vec<DVec2> {
            (0..n)
                .map(|k| {
                    let a = TAU * k as f64 / n as f64;
                    DVec2::new(radius * a.cos(), radius * a.sin())
                })
                .collect()
        };
        let inner = circle(r_poly);
        let outer = circle(r_poly + t);
        let s = 10.0 * r.max(h);
        let ground = terrain(rect(-s, -s, s, s), vec![reversed(&outer)]);
        let floor = terrain(inner.clone(), vec![]);
        self.build(vec![
            object("ground", "TINRelief", vec![ground, floor]),
            object(
                "well",
                "Building",
                prism(&outer, &[reversed(&inner)], 0.0, h),
            ),
        ])
    }

    /// A square courtyard: floor of side `l` at z = 0 (centred at the
    /// origin) enclosed by a ring building of height `h` and thickness
    /// max(l/2, 1); terrain outside, side 20 × max(l, h). Probe: the floor
    /// centre, with a = l / (2h), s = a / √(1 + a²): A = (4/π) s atan(s).
    pub fn square_courtyard(&self, l: f64, h: f64) -> Scene {
        let t = (l / 2.0).max(1.0);
        let inner = rect(-l / 2.0, -l / 2.0, l / 2.0, l / 2.0);
        let outer = rect(-l / 2.0 - t, -l / 2.0 - t, l / 2.0 + t, l / 2.0 + t);
        let s = 10.0 * l.max(h);
        let ground = terrain(rect(-s, -s, s, s), vec![reversed(&outer)]);
        let floor = terrain(inner.clone(), vec![]);
        self.build(vec![
            object("ground", "TINRelief", vec![ground, floor]),
            object(
                "courtyard",
                "Building",
                prism(&outer, &[reversed(&inner)], 0.0, h),
            ),
        ])
    }

    /// Streams local-metre objects through the builder as a file in this
    /// site's CRS would be.
    fn build(&self, mut objects: Vec<CityObject>) -> Scene {
        let frame = LocalFrame::new(self.crs.clone(), self.origin);
        let t = frame.transform();
        for o in &mut objects {
            for s in &mut o.surfaces {
                for p in &mut s.polygons {
                    for r in std::iter::once(&mut p.exterior).chain(&mut p.interiors) {
                        for q in &mut r.points {
                            *q = t.to_source(*q);
                        }
                    }
                }
            }
        }
        let mut b = SceneBuilder::new().with_origin(self.origin);
        b.begin_input(std::path::Path::new("<synthetic>"));
        b.header(&Header {
            format: Format::CityGml,
            version: "2.0".into(),
            crs: self.crs.clone(),
            envelope: None,
            late_appearances: false,
        });
        for o in objects {
            b.object(o);
        }
        b.finish();
        b.build()
    }
}

/// Every analytic scene at `site` with its probes, each under a name for
/// test messages: open ground, a wall, a street canyon, a circular well and
/// a square courtyard.
pub fn analytic(site: &Site) -> Vec<(&'static str, Scene, Vec<Probe>)> {
    vec![
        ("open ground", site.open_ground(200.0), open_ground_probes()),
        ("wall", site.wall(20.0, 10.0, 4.0), wall_probes(10.0, 4.0)),
        (
            "street canyon",
            site.street_canyon(10.0, 10.0, 400.0),
            street_canyon_probes(10.0, 10.0),
        ),
        (
            "circular well",
            site.circular_well(5.0, 10.0, 64),
            circular_well_probes(5.0, 10.0),
        ),
        (
            "square courtyard",
            site.square_courtyard(20.0, 10.0),
            square_courtyard_probes(20.0, 10.0),
        ),
    ]
}

/// [`Site::open_ground`] at [`Site::local`].
pub fn open_ground(size: f64) -> Scene {
    Site::local().open_ground(size)
}

/// [`Site::wall`] at [`Site::local`].
pub fn wall(length: f64, height: f64, thickness: f64) -> Scene {
    Site::local().wall(length, height, thickness)
}

/// [`Site::street_canyon`] at [`Site::local`].
pub fn street_canyon(w: f64, h: f64, len: f64) -> Scene {
    Site::local().street_canyon(w, h, len)
}

/// [`Site::circular_well`] at [`Site::local`].
pub fn circular_well(r: f64, h: f64, segments: usize) -> Scene {
    Site::local().circular_well(r, h, segments)
}

/// [`Site::square_courtyard`] at [`Site::local`].
pub fn square_courtyard(l: f64, h: f64) -> Scene {
    Site::local().square_courtyard(l, h)
}

/// Probes of [`Site::open_ground`]: the centre.
pub fn open_ground_probes() -> Vec<Probe> {
    vec![Probe {
        name: "open ground centre",
        p: Vec3::ZERO,
        n: Vec3::Z,
        uniform: 1.0,
        cie_overcast: Some(1.0),
    }]
}

/// Probes of [`Site::wall`]: the south face centre and the roof centre.
pub fn wall_probes(height: f64, thickness: f64) -> Vec<Probe> {
    vec![
        Probe {
            name: "wall south face centre",
            p: Vec3::new(0.0, 0.0, (height / 2.0) as f32),
            n: Vec3::NEG_Y,
            uniform: 0.5,
            cie_overcast: Some(0.396),
        },
        Probe {
            name: "wall roof centre",
            p: Vec3::new(0.0, (thickness / 2.0) as f32, height as f32),
            n: Vec3::Z,
            uniform: 1.0,
            cie_overcast: Some(1.0),
        },
    ]
}

/// Probes of [`Site::street_canyon`] (uniform sky, infinite-canyon
/// formulas, at y = 0): the floor midpoint, W / √(W² + 4H²); floor points
/// at x = ±W/4 seeing the wall tops under angles a1, a2 from the vertical,
/// (sin a1 + sin a2) / 2; points on the west wall's inner face (x = −W/2,
/// normal +x) at heights H/4, H/2 and 3H/4, (1 − (H − z) / √(W² + (H − z)²)) / 2.
pub fn street_canyon_probes(w: f64, h: f64) -> Vec<Probe> {
    let floor = |name, x: f64| {
        let a1 = ((w / 2.0 + x) / h).atan();
        let a2 = ((w / 2.0 - x) / h).atan();
        Probe {
            name,
            p: Vec3::new(x as f32, 0.0, 0.0),
            n: Vec3::Z,
            uniform: (a1.sin() + a2.sin()) / 2.0,
            cie_overcast: None,
        }
    };
    let wall = |name, z: f64| Probe {
        name,
        p: Vec3::new((-w / 2.0) as f32, 0.0, z as f32),
        n: Vec3::X,
        uniform: (1.0 - (h - z) / (w * w + (h - z) * (h - z)).sqrt()) / 2.0,
        cie_overcast: None,
    };
    vec![
        floor("canyon floor midpoint", 0.0),
        floor("canyon floor at x = -W/4", -w / 4.0),
        floor("canyon floor at x = +W/4", w / 4.0),
        wall("canyon west wall at H/4", h / 4.0),
        wall("canyon west wall at H/2", h / 2.0),
        wall("canyon west wall at 3H/4", 3.0 * h / 4.0),
    ]
}

/// Probe of [`Site::circular_well`]: the floor centre, R² / (R² + H²).
pub fn circular_well_probes(r: f64, h: f64) -> Vec<Probe> {
    vec![Probe {
        name: "well floor centre",
        p: Vec3::ZERO,
        n: Vec3::Z,
        uniform: r * r / (r * r + h * h),
        cie_overcast: None,
    }]
}

/// Probe of [`Site::square_courtyard`]: the floor centre,
/// (4/π) s atan(s) with a = L / (2H), s = a / √(1 + a²).
pub fn square_courtyard_probes(l: f64, h: f64) -> Vec<Probe> {
    let a = l / (2.0 * h);
    let s = a / (1.0 + a * a).sqrt();
    vec![Probe {
        name: "courtyard floor centre",
        p: Vec3::ZERO,
        n: Vec3::Z,
        uniform: 4.0 / PI * s * s.atan(),
        cie_overcast: None,
    }]
}

// ---- geometry helpers (local metres) ----

/// Counter-clockwise rectangle seen from above.
fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<DVec2> {
    vec![
        DVec2::new(x0, y0),
        DVec2::new(x1, y0),
        DVec2::new(x1, y1),
        DVec2::new(x0, y1),
    ]
}

fn reversed(r: &[DVec2]) -> Vec<DVec2> {
    r.iter().rev().copied().collect()
}

fn ring(points: impl IntoIterator<Item = DVec3>) -> Ring {
    Ring {
        id: None,
        points: points.into_iter().collect(),
        uv: None,
    }
}

fn at_z(r: &[DVec2], z: f64) -> Ring {
    ring(r.iter().map(|p| p.extend(z)))
}

fn polygon(exterior: Ring, interiors: Vec<Ring>) -> Polygon {
    Polygon {
        exterior,
        interiors,
        ..Polygon::default()
    }
}

fn surface(kind: SurfaceType, polygons: Vec<Polygon>) -> Surface {
    Surface {
        id: None,
        kind,
        lod: Lod::new(2),
        polygons,
    }
}

/// A terrain surface at z = 0: `outer` counter-clockwise, holes clockwise.
fn terrain(outer: Vec<DVec2>, holes: Vec<Vec<DVec2>>) -> Surface {
    surface(
        SurfaceType::Terrain,
        vec![polygon(
            at_z(&outer, 0.0),
            holes.iter().map(|h| at_z(h, 0.0)).collect(),
        )],
    )
}

/// A closed, outward-facing prism over a footprint (`outer`
/// counter-clockwise, `holes` clockwise, seen from above) from `z0` to
/// `z1`: roof, walls (one quad per footprint edge) and ground surface.
fn prism(outer: &[DVec2], holes: &[Vec<DVec2>], z0: f64, z1: f64) -> Vec<Surface> {
    let roof = polygon(at_z(outer, z1), holes.iter().map(|h| at_z(h, z1)).collect());
    let bottom = polygon(
        at_z(&reversed(outer), z0),
        holes.iter().map(|h| at_z(&reversed(h), z0)).collect(),
    );
    // each wall faces the right side of its edge: outward for a
    // counter-clockwise outer ring, into the hole for a clockwise hole
    let mut walls = Vec::new();
    for r in std::iter::once(outer).chain(holes.iter().map(Vec::as_slice)) {
        for k in 0..r.len() {
            let (a, b) = (r[k], r[(k + 1) % r.len()]);
            walls.push(polygon(
                ring([a.extend(z0), b.extend(z0), b.extend(z1), a.extend(z1)]),
                vec![],
            ));
        }
    }
    vec![
        surface(SurfaceType::Roof, vec![roof]),
        surface(SurfaceType::Wall, walls),
        surface(SurfaceType::Ground, vec![bottom]),
    ]
}

fn object(id: &str, kind: &str, surfaces: Vec<Surface>) -> CityObject {
    CityObject {
        id: id.into(),
        kind: kind.into(),
        parent: None,
        surfaces,
        lods_present: vec![Lod::new(2)],
        line: 0,
    }
}
