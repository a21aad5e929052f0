//! The terrain: every triangle of a Terrain surface (TINRelief, CityJSON
//! LandUse) of all inputs, with a [`Grid`] over them, answering "how low
//! is the terrain under this footprint?" and "how high is it here?".
//! [`Layer::RoadsAndWater`] is the ground that stands in where no terrain
//! lies under a footprint: the traffic and water surfaces of roads,
//! railways, squares and water bodies (3dfier cuts its terrain into land
//! use, roads and water, so a house on a street touches only the road).
//!
//! Under a footprint means over it where terrain covers the footprint; where
//! it does not (terrain that has the buildings cut out, as 3dfier's and the
//! bench city's, touches a footprint only along its edge, and the vertices
//! of two sources rarely meet to the millimetre) it means within
//! [`TERRAIN_REACH_M`] of it: on a slope s the lowest point found then lies
//! up to `s × TERRAIN_REACH_M` lower than the footprint's edge (1 cm at
//! 20 %).

use glam::{DVec2, DVec3};
use skylit_read::SurfaceType;
use skylit_scene::Scene;

use super::grid::{Box2, Grid};
use super::plane::{barycentric, ccw, clip_convex, cross, grow_convex, in_triangle, signed_area};

/// How far outside a footprint terrain still counts as under it, metres.
pub const TERRAIN_REACH_M: f64 = 0.05;

/// A terrain triangle seen from above: corners counter-clockwise in the
/// plane, their heights.
#[derive(Debug, Clone, Copy)]
struct Facet {
    p: [DVec2; 3],
    z: [f64; 3],
}

impl Facet {
    /// Height at `p` (inside or on the triangle).
    fn height(&self, p: DVec2) -> f64 {
        let w = barycentric(p, &self.p);
        w[0] * self.z[0] + w[1] * self.z[1] + w[2] * self.z[2]
    }

    /// Upward unit normal.
    fn normal(&self) -> DVec3 {
        let a = self.p[0].extend(self.z[0]);
        let b = self.p[1].extend(self.z[1]);
        let c = self.p[2].extend(self.z[2]);
        (b - a).cross(c - a).normalize_or(DVec3::Z)
    }
}

/// Which surfaces make the ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layer {
    /// Terrain surfaces (TINRelief, CityJSON LandUse).
    Terrain,
    /// Traffic and water surfaces of objects that lie on the ground (not
    /// bridges or tunnels).
    RoadsAndWater,
}

impl Layer {
    /// True when `kind` (a surface type) of an object of type `object`
    /// belongs to the layer.
    fn holds(self, kind: SurfaceType, object: &str) -> bool {
        match self {
            Layer::Terrain => kind == SurfaceType::Terrain,
            Layer::RoadsAndWater => {
                matches!(kind, SurfaceType::Traffic | SurfaceType::Water)
                    && !object.starts_with("Bridge")
                    && !object.starts_with("Tunnel")
            }
        }
    }
}

/// The terrain (or another ground layer) of a scene.
#[derive(Debug, Clone)]
pub struct Terrain {
    facets: Vec<Facet>,
    grid: Grid,
    /// Objects with terrain triangles.
    pub objects: usize,
}

/// The lowest terrain under a footprint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lowest {
    /// Height, local metres.
    pub z_m: f64,
    /// Where, local metres.
    pub at: DVec2,
}

impl Terrain {
    /// The triangles of `layer` in `scene` (vertical ones, which have no
    /// height of their own in the plane, left out).
    pub fn of(scene: &Scene, layer: Layer) -> Terrain {
        let mut triangles = Vec::new();
        let mut objects = std::collections::BTreeSet::new();
        for t in &scene.triangles {
            let surface = scene.surface_of(t);
            if !layer.holds(surface.kind, &scene.objects[surface.object as usize].kind) {
                continue;
            }
            objects.insert(surface.object);
            triangles.push(t.p.map(|p| p.as_dvec3()));
        }
        Terrain {
            objects: objects.len(),
            ..Terrain::from_triangles(&triangles)
        }
    }

    /// Terrain of these triangles (local metres; vertical ones left out).
    fn from_triangles(triangles: &[[DVec3; 3]]) -> Terrain {
        let mut facets = Vec::new();
        for p3 in triangles {
            let flat = p3.map(DVec3::truncate);
            let p = ccw(flat);
            if cross(p[0], p[1], p[2]).abs() <= 1e-9 {
                continue;
            }
            // heights in the same corner order as the plane corners
            let z = if p == flat {
                p3.map(|q| q.z)
            } else {
                [p3[0].z, p3[2].z, p3[1].z]
            };
            facets.push(Facet { p, z });
        }
        let boxes: Vec<Box2> = facets.iter().map(|f| Box2::around(f.p)).collect();
        Terrain {
            grid: Grid::build(&boxes),
            facets,
            objects: 1,
        }
    }

    /// No ground at all.
    pub fn empty() -> Terrain {
        Terrain {
            facets: Vec::new(),
            grid: Grid::build(&[]),
            objects: 0,
        }
    }

    /// True when the scene has no terrain.
    pub fn is_empty(&self) -> bool {
        self.facets.is_empty()
    }

    /// Terrain triangles.
    pub fn triangles(&self) -> usize {
        self.facets.len()
    }

    /// The lowest terrain point under the footprint triangles
    /// (counter-clockwise); `None` when there is none.
    ///
    /// Where terrain covers at least half of the footprint, the lowest
    /// point of the terrain strictly over it; else (terrain with the
    /// buildings cut out, a footprint at the terrain's edge) the lowest
    /// within [`TERRAIN_REACH_M`] of it. Exact for the terrain as
    /// triangles: the lowest point of a plane over a convex piece is one of
    /// its corners, so each terrain triangle is clipped to each footprint
    /// triangle (grown, for the second pass) and its corners looked at.
    pub fn lowest_under(&self, footprint: &[[DVec2; 3]]) -> Option<Lowest> {
        let area: f64 = footprint
            .iter()
            .map(|f| cross(f[0], f[1], f[2]) * 0.5)
            .sum();
        let (lowest, covered) = self.lowest_within(footprint, 0.0);
        if covered >= 0.5 * area {
            return lowest;
        }
        self.lowest_within(footprint, TERRAIN_REACH_M).0
    }

    /// The lowest terrain point within `reach` of the footprint, and the
    /// area of terrain within that reach.
    fn lowest_within(&self, footprint: &[[DVec2; 3]], reach: f64) -> (Option<Lowest>, f64) {
        let mut best: Option<Lowest> = None;
        let mut covered = 0.0;
        let mut candidates = Vec::new();
        for f in footprint {
            let clip = if reach > 0.0 {
                grow_convex(f, reach)
            } else {
                f.to_vec()
            };
            self.grid
                .query(&Box2::around(clip.iter().copied()), &mut candidates);
            for &c in &candidates {
                let facet = &self.facets[c as usize];
                let piece = clip_convex(&facet.p, &clip);
                if piece.len() >= 3 {
                    covered += signed_area(&piece).max(0.0);
                }
                for p in piece {
                    let z = facet.height(p);
                    if best.is_none_or(|b| z < b.z_m) {
                        best = Some(Lowest { z_m: z, at: p });
                    }
                }
            }
        }
        (best, covered)
    }

    /// The highest terrain at `p` and its upward normal; `None` off the
    /// terrain.
    pub fn surface_at(&self, p: DVec2) -> Option<(f64, DVec3)> {
        let cell = self.grid.cell_of(p)?;
        self.grid
            .cell_items(cell)
            .iter()
            .map(|&i| &self.facets[i as usize])
            .filter(|f| in_triangle(p, &f.p))
            .map(|f| (f.height(p), f.normal()))
            .max_by(|a, b| a.0.total_cmp(&b.0))
    }
}

/// The ground of a scene: the terrain, and the roads and water that stand
/// in where no terrain lies under a footprint.
#[derive(Debug, Clone)]
pub struct Ground {
    /// Terrain surfaces.
    pub terrain: Terrain,
    /// Traffic and water surfaces on the ground (empty when the scene has
    /// no terrain: without terrain, ground contact is not checked).
    pub roads_and_water: Terrain,
}

impl Ground {
    /// The ground of `scene`.
    pub fn of(scene: &Scene) -> Ground {
        let terrain = Terrain::of(scene, Layer::Terrain);
        let roads_and_water = if terrain.is_empty() {
            Terrain::empty()
        } else {
            Terrain::of(scene, Layer::RoadsAndWater)
        };
        Ground {
            terrain,
            roads_and_water,
        }
    }

    /// The lowest ground under a footprint and the layer it came from:
    /// the terrain's, else the roads' and water's.
    pub fn lowest_under(&self, footprint: &[[DVec2; 3]]) -> Option<(Lowest, Layer)> {
        self.terrain
            .lowest_under(footprint)
            .map(|l| (l, Layer::Terrain))
            .or_else(|| {
                self.roads_and_water
                    .lowest_under(footprint)
                    .map(|l| (l, Layer::RoadsAndWater))
            })
    }

    /// The highest ground at `p` and its normal: the terrain's, else the
    /// roads' and water's.
    pub fn surface_at(&self, p: DVec2) -> Option<(f64, DVec3)> {
        self.terrain
            .surface_at(p)
            .or_else(|| self.roads_and_water.surface_at(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plane z = 10 + 0.2 x + 0.1 y on a 2 m grid over [0, 20]², as
    /// triangles; cells for which `keep(x, y)` (their corner) is false left
    /// out.
    fn sloped(keep: impl Fn(f64, f64) -> bool) -> Terrain {
        let z = |x: f64, y: f64| 10.0 + 0.2 * x + 0.1 * y;
        let mut tris = Vec::new();
        for j in 0..10 {
            for i in 0..10 {
                let (x, y) = (f64::from(i) * 2.0, f64::from(j) * 2.0);
                if !keep(x, y) {
                    continue;
                }
                let c = [(x, y), (x + 2.0, y), (x + 2.0, y + 2.0), (x, y + 2.0)]
                    .map(|(x, y)| DVec3::new(x, y, z(x, y)));
                tris.push([c[0], c[1], c[2]]);
                tris.push([c[0], c[3], c[2]]); // clockwise: made counter-clockwise
            }
        }
        Terrain::from_triangles(&tris)
    }

    fn square(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[DVec2; 3]> {
        let (a, b, c, d) = (
            DVec2::new(x0, y0),
            DVec2::new(x1, y0),
            DVec2::new(x1, y1),
            DVec2::new(x0, y1),
        );
        vec![[a, b, c], [a, c, d]]
    }

    #[test]
    fn lowest_under_a_footprint_is_its_downhill_corner() {
        let t = sloped(|_, _| true);
        // a footprint off the grid's vertices: the lowest point is its corner
        let low = t.lowest_under(&square(3.3, 5.5, 9.1, 8.7)).unwrap();
        assert!((low.z_m - (10.0 + 0.66 + 0.55)).abs() < 1e-9, "{low:?}");
        assert!((low.at - DVec2::new(3.3, 5.5)).length() < 1e-9);
        assert_eq!(t.lowest_under(&square(30.0, 30.0, 32.0, 32.0)), None);
    }

    #[test]
    fn terrain_with_the_footprint_cut_out_is_met_at_its_edge() {
        // the cells of [4, 10] x [4, 8] are cut out, as 3dfier cuts buildings
        let inside = |x: f64, y: f64| (4.0..10.0).contains(&x) && (4.0..8.0).contains(&y);
        let t = sloped(|x, y| !inside(x, y));
        let low = t.lowest_under(&square(4.0, 4.0, 10.0, 8.0)).unwrap();
        let expected = 10.0 + 0.8 + 0.4;
        // within the reach the terrain outside may be up to slope x reach lower
        assert!(
            low.z_m <= expected + 1e-9 && low.z_m >= expected - 0.3 * TERRAIN_REACH_M,
            "{low:?}"
        );
        // a footprint mostly over the terrain, past its edge: the lowest of
        // the covered part, strictly
        let most = t.lowest_under(&square(17.0, 10.0, 21.0, 12.0)).unwrap();
        assert!((most.z_m - (10.0 + 3.4 + 1.0)).abs() < 1e-9, "{most:?}");
        // a quarter over it: the lowest within reach
        let quarter = t.lowest_under(&square(19.0, 10.0, 23.0, 12.0)).unwrap();
        let edge = 10.0 + 3.8 + 1.0;
        assert!(
            quarter.z_m <= edge && quarter.z_m >= edge - 0.3 * TERRAIN_REACH_M,
            "{quarter:?}"
        );
    }

    #[test]
    fn surface_at_interpolates_and_gives_the_normal() {
        let t = sloped(|_, _| true);
        let (z, n) = t.surface_at(DVec2::new(7.3, 1.1)).unwrap();
        assert!((z - (10.0 + 1.46 + 0.11)).abs() < 1e-9);
        let expected = DVec3::new(-0.2, -0.1, 1.0).normalize();
        assert!((n - expected).length() < 1e-9, "{n:?}");
        assert!(t.surface_at(DVec2::new(-1.0, 5.0)).is_none());
    }
}
