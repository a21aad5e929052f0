//! Integration tests of the readers: real city models from the shared data
//! folder, and tiny inputs written by the tests themselves.

use std::collections::BTreeMap;
use std::path::Path;

use skylit_read::{
    read_path, CityObject, CollectedModel, Level, LodChoice, ReadError, ReadOptions, ReadReport,
    SurfaceType, TextureLocation, TextureStatus,
};

use skylit_testkit::{data, temp_dir};

fn read(path: &Path) -> (CollectedModel, ReadReport) {
    read_with(path, &ReadOptions::default())
}

fn read_with(path: &Path, options: &ReadOptions) -> (CollectedModel, ReadReport) {
    let mut model = CollectedModel::default();
    let report = read_path(path, options, &mut model)
        .unwrap_or_else(|e| panic!("{} failed: {e}", path.display()));
    (model, report)
}

/// Writes `text` to a file in a temp folder and reads it.
fn read_text(name: &str, file: &str, text: &str) -> (CollectedModel, ReadReport) {
    let dir = temp_dir(name);
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    read(&path)
}

fn count_kind(m: &CollectedModel, kind: &str) -> usize {
    m.objects.iter().filter(|o| o.kind == kind).count()
}

fn polygons(m: &CollectedModel) -> usize {
    m.objects
        .iter()
        .flat_map(|o| &o.surfaces)
        .map(|s| s.polygons.len())
        .sum()
}

fn errors(report: &ReadReport) -> Vec<String> {
    report
        .diagnostics
        .kinds()
        .filter(|(_, s)| s.level == Level::Error)
        .map(|(k, s)| {
            format!(
                "{k} x{}: {:?}",
                s.count,
                s.examples.first().map(|e| e.to_string())
            )
        })
        .collect()
}

/// A CityGML 2.0 document around `members` (cityObjectMember contents and
/// anything else at model level).
fn citygml2(members: &str) -> String {
    format!(
        r##"<?xml version="1.0" encoding="UTF-8"?>
<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0"
  xmlns:bldg="http://www.opengis.net/citygml/building/2.0"
  xmlns:gen="http://www.opengis.net/citygml/generics/2.0"
  xmlns:app="http://www.opengis.net/citygml/appearance/2.0"
  xmlns:gml="http://www.opengis.net/gml" xmlns:xlink="http://www.w3.org/1999/xlink">
{members}
</core:CityModel>
"##
    )
}

/// A square polygon at height `z` with an id and a ring id.
fn square(id: &str, z: f64) -> String {
    format!(
        r#"<gml:Polygon gml:id="{id}"><gml:exterior><gml:LinearRing gml:id="{id}_r"><gml:posList srsDimension="3">0 0 {z} 1 0 {z} 1 1 {z} 0 1 {z} 0 0 {z}</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon>"#
    )
}

mod real_data {
    use super::*;

    #[test]
    fn london_buildings_polygons_and_holes() {
        let Some(p) = data("london_lod2_citygml20/London_LOD2.gml") else {
            return;
        };
        let (m, report) = read(&p);
        assert_eq!(count_kind(&m, "Building"), 425);
        assert_eq!(polygons(&m), 7389);
        let rings: usize = m
            .objects
            .iter()
            .flat_map(|o| &o.surfaces)
            .flat_map(|s| &s.polygons)
            .map(|p| p.interiors.len())
            .sum();
        assert_eq!(rings, 15);
        let holes = m
            .objects
            .iter()
            .flat_map(|o| &o.surfaces)
            .flat_map(|s| &s.polygons)
            .filter(|p| !p.interiors.is_empty())
            .count();
        assert_eq!(holes, 13);
        // the solid's xlinks point at the thematic surfaces: no polygon is unclassified
        let unclassified = m
            .objects
            .iter()
            .flat_map(|o| &o.surfaces)
            .filter(|s| s.kind == SurfaceType::Unclassified)
            .count();
        assert_eq!(unclassified, 0);
        assert!(errors(&report).is_empty(), "{:?}", errors(&report));
        // lines: the first building starts on line 6, its first polygon on line 308
        assert_eq!(m.objects[0].line, 6);
        let first = m.objects[0]
            .surfaces
            .iter()
            .flat_map(|s| &s.polygons)
            .find(|p| {
                p.id.as_deref()
                    == Some("osgb1000001801369007_32f53f76-e8f6-4602-94b5-6d6f13e96a3a_2_poly")
            })
            .unwrap();
        assert_eq!(first.line, 308);
        let h = m.header.unwrap();
        assert_eq!(h.version, "2.0");
        assert_eq!(h.crs.epsg, Some(27700));
        assert!(report.bytes > 11_000_000);
    }

    #[test]
    fn nrw_citygml10_buildings_and_parts() {
        let Some(p) = data("nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml") else {
            return;
        };
        let (m, report) = read(&p);
        assert_eq!(count_kind(&m, "Building"), 141);
        assert_eq!(count_kind(&m, "BuildingPart"), 40);
        assert_eq!(polygons(&m), 1869);
        assert!(m
            .objects
            .iter()
            .filter(|o| o.kind == "BuildingPart")
            .all(|o| o.parent.is_some()));
        assert!(errors(&report).is_empty(), "{:?}", errors(&report));
        let h = m.header.unwrap();
        assert_eq!(h.version, "1.0");
        assert_eq!(h.crs.epsg, Some(25832));
        assert!(h.envelope.is_some());
    }

    #[test]
    fn plateau_buildings_with_textures() {
        let Some(p) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
        else {
            return;
        };
        let (m, report) = read(&p);
        assert_eq!(count_kind(&m, "Building"), 13);
        assert_eq!(count_kind(&m, "BuildingPart"), 2);
        assert_eq!(m.textures.len(), 3);
        assert!(m.textures.iter().all(|t| t.status == TextureStatus::Found));
        // the appearance comes after the objects: late texture coordinates
        assert_eq!(m.late.len(), 335);
        assert_eq!(report.themes, vec!["rgbTexture".to_string()]);
        assert!(report.diagnostics.count_of("ade-element-skipped") > 0);
        assert!(errors(&report).is_empty(), "{:?}", errors(&report));
        assert!(m.header.unwrap().crs.is_geographic());
    }

    #[test]
    fn plateau_dem_tin_triangles() {
        let Some(p) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/dem/523965_dem_6697_05_op.gml")
        else {
            return;
        };
        let (m, report) = read(&p);
        let tins: Vec<&CityObject> = m.objects.iter().filter(|o| o.kind == "TINRelief").collect();
        assert_eq!(tins.len(), 2);
        let triangles: usize = tins
            .iter()
            .flat_map(|o| &o.surfaces)
            .map(|s| s.polygons.len())
            .sum();
        assert_eq!(triangles, 1066);
        assert!(tins.iter().all(
            |o| o.parent.is_some() && o.surfaces.iter().all(|s| s.kind == SurfaceType::Terrain)
        ));
        assert_eq!(count_kind(&m, "ReliefFeature"), 2);
        assert!(errors(&report).is_empty(), "{:?}", errors(&report));
    }

    #[test]
    fn opera_lyon_citygml30_polygons() {
        let Some(p) = data(
            "ogc_citygml30_buildings/Opera-Lyon_CityGML3.0_LOD2_with_xAL3_FullyStructured.gml",
        ) else {
            return;
        };
        let (m, report) = read(&p);
        assert_eq!(polygons(&m), 2279);
        assert_eq!(m.header.unwrap().version, "3.0");
        assert!(errors(&report).is_empty(), "{:?}", errors(&report));
    }

    #[test]
    fn every_shared_citygml_file_reads_without_errors() {
        let Some(root) = data("") else { return };
        let mut files = Vec::new();
        let mut stack = vec![root];
        while let Some(dir) = stack.pop() {
            for e in std::fs::read_dir(&dir).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.extension().is_some_and(|x| x == "gml") {
                    files.push(p);
                }
            }
        }
        files.sort();
        assert!(files.len() >= 15);
        for f in files {
            let (m, report) = read(&f);
            assert!(!m.objects.is_empty(), "{}", f.display());
            assert!(
                errors(&report).is_empty(),
                "{}: {:?}",
                f.display(),
                errors(&report)
            );
        }
    }
}

mod versions {
    use super::*;

    /// Vertex sets per surface type, rounded to millimetres.
    fn signature(m: &CollectedModel, exterior_only: bool) -> BTreeMap<String, Vec<Vec<[i64; 3]>>> {
        let mut out: BTreeMap<String, Vec<Vec<[i64; 3]>>> = BTreeMap::new();
        for o in &m.objects {
            for s in &o.surfaces {
                if exterior_only && s.kind == SurfaceType::Interior {
                    continue;
                }
                for p in &s.polygons {
                    let mut v: Vec<[i64; 3]> = p
                        .exterior
                        .points
                        .iter()
                        .map(|q| {
                            [
                                (q.x * 1000.0).round() as i64,
                                (q.y * 1000.0).round() as i64,
                                (q.z * 1000.0).round() as i64,
                            ]
                        })
                        .collect();
                    v.sort();
                    out.entry(format!("{}/{}", s.kind.name(), s.lod))
                        .or_default()
                        .push(v);
                }
            }
        }
        for v in out.values_mut() {
            v.sort();
        }
        out
    }

    fn compare(v2: &str, v3: &str, exterior_only: bool) {
        let (Some(a), Some(b)) = (
            data(&format!(
                "sig3d_building_examples_citygml20_30/CityGMLv2/{v2}"
            )),
            data(&format!(
                "sig3d_building_examples_citygml20_30/CityGMLv3/{v3}"
            )),
        ) else {
            return;
        };
        let options = ReadOptions::default();
        let (ma, _) = read_with(&a, &options);
        let (mb, _) = read_with(&b, &options);
        let (sa, sb) = (signature(&ma, exterior_only), signature(&mb, exterior_only));
        assert!(!sa.is_empty());
        let strip_lod =
            |s: &BTreeMap<String, Vec<Vec<[i64; 3]>>>| -> BTreeMap<String, Vec<Vec<[i64; 3]>>> {
                let mut out: BTreeMap<String, Vec<Vec<[i64; 3]>>> = BTreeMap::new();
                for (k, v) in s {
                    let kind = k.split('/').next().unwrap().to_string();
                    out.entry(kind).or_default().extend(v.iter().cloned());
                }
                for v in out.values_mut() {
                    v.sort();
                }
                out
            };
        let (sa, sb) = if exterior_only {
            (strip_lod(&sa), strip_lod(&sb))
        } else {
            (sa, sb)
        };
        if sa != sb {
            let keys = |s: &BTreeMap<String, Vec<Vec<[i64; 3]>>>| -> Vec<String> {
                s.iter().map(|(k, v)| format!("{k}:{}", v.len())).collect()
            };
            let only_a: Vec<_> = sa
                .values()
                .flatten()
                .filter(|p| !sb.values().flatten().any(|q| q == *p))
                .collect();
            let only_b: Vec<_> = sb
                .values()
                .flatten()
                .filter(|p| !sa.values().flatten().any(|q| q == *p))
                .collect();
            panic!(
                "{v2} vs {v3}: {:?} vs {:?}; only in 2.0: {only_a:?}; only in 3.0: {only_b:?}",
                keys(&sa),
                keys(&sb)
            );
        }
    }

    #[test]
    fn citygml20_and_30_give_the_same_polygons() {
        for name in [
            "Building_LOD0-EPSG25832.gml",
            "Building_LOD1-EPSG25832.gml",
            "Building_LOD2-EPSG25832.gml",
            "Building_and_garage_LOD2-EPSG25832.gml",
        ] {
            compare(name, name, false);
        }
    }

    #[test]
    fn local_engineering_crs_reaches_the_header() {
        for v in ["CityGMLv2", "CityGMLv3"] {
            let Some(p) = data(&format!(
                "sig3d_building_examples_citygml20_30/{v}/Building_LOD1-LocalEngineeringCRS.gml"
            )) else {
                return;
            };
            let (m, report) = read(&p);
            let h = m.header.unwrap();
            assert_eq!(h.crs.kind, skylit_read::CrsKind::Local, "{v}");
            assert!(h.envelope.is_some());
            assert!(
                report.diagnostics.is_empty(),
                "{v}: {:?}",
                report.diagnostics
            );
        }
    }

    #[test]
    fn citygml20_lod4_and_30_lod3_share_the_exterior() {
        compare(
            "Building_LOD4-EPSG25832.gml",
            "Building_LOD3-EPSG25832.gml",
            true,
        );
    }
}

mod inputs {
    use super::*;
    use std::io::Write;

    #[test]
    fn gzip_input_reads_like_the_plain_file() {
        let Some(src) = data("nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml") else {
            return;
        };
        let dir = temp_dir("gz");
        let gz = dir.join("tile.gml.gz");
        let mut enc = flate2::write::GzEncoder::new(
            std::fs::File::create(&gz).unwrap(),
            flate2::Compression::fast(),
        );
        enc.write_all(&std::fs::read(&src).unwrap()).unwrap();
        enc.finish().unwrap();
        let (m, report) = read(&gz);
        assert_eq!(polygons(&m), 1869);
        assert_eq!(report.bytes, std::fs::metadata(&src).unwrap().len());
        // without the extension the content decides
        let unnamed = dir.join("tile.bin");
        std::fs::copy(&gz, &unnamed).unwrap();
        assert_eq!(polygons(&read(&unnamed).0), 1869);
    }

    #[test]
    fn zip_input_finds_model_and_texture_members() {
        for method in [
            zip::CompressionMethod::Deflated,
            zip::CompressionMethod::Stored,
        ] {
            zip_with(method);
        }
    }

    fn zip_with(method: zip::CompressionMethod) {
        let Some(src) = data("plateau_yokosuka_textured_dem_citygml20/udx/bldg") else {
            return;
        };
        let dir = temp_dir("zip");
        let zip_path = dir.join(format!("bldg-{method}.zip"));
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&zip_path).unwrap());
        let options = zip::write::SimpleFileOptions::default().compression_method(method);
        let gml = "52397519_bldg_6697_op.gml";
        zip.start_file(format!("udx/bldg/{gml}"), options).unwrap();
        zip.write_all(&std::fs::read(src.join(gml)).unwrap())
            .unwrap();
        let app = src.join("52397519_bldg_6697_appearance");
        let mut images: Vec<_> = std::fs::read_dir(&app)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        images.sort();
        for img in &images {
            let name = img.file_name().unwrap().to_string_lossy();
            zip.start_file(
                format!("udx/bldg/52397519_bldg_6697_appearance/{name}"),
                options,
            )
            .unwrap();
            zip.write_all(&std::fs::read(img).unwrap()).unwrap();
        }
        zip.finish().unwrap();
        let (m, _) = read(&zip_path);
        assert_eq!(count_kind(&m, "Building"), 13);
        assert_eq!(m.textures.len(), 3);
        for t in &m.textures {
            assert_eq!(t.status, TextureStatus::Found, "{t:?}");
            assert!(
                matches!(&t.location, Some(TextureLocation::ZipMember { member, .. })
                if member.starts_with("udx/bldg/52397519_bldg_6697_appearance/"))
            );
        }
    }

    #[test]
    fn prefixes_do_not_matter_only_namespaces() {
        // odd prefixes, a default namespace, and a prefix rebound to an ADE inside
        let text = r#"<m:CityModel xmlns:m="http://www.opengis.net/citygml/2.0" xmlns="http://www.opengis.net/citygml/building/2.0" xmlns:g="http://www.opengis.net/gml">
<m:cityObjectMember><Building g:id="b"><lod1MultiSurface><g:MultiSurface><g:surfaceMember><g:Polygon><g:exterior><g:LinearRing><g:posList>0 0 0 1 0 0 1 1 0</g:posList></g:LinearRing></g:exterior></g:Polygon></g:surfaceMember></g:MultiSurface></lod1MultiSurface>
<x:thing xmlns:x="https://example.org/ade" xmlns:g="https://example.org/not-gml"><g:Polygon/></x:thing></Building></m:cityObjectMember></m:CityModel>"#;
        let (m, report) = read_text("prefixes", "p.gml", text);
        assert_eq!(polygons(&m), 1);
        assert_eq!(report.diagnostics.count_of("ade-element-skipped"), 1);
    }

    #[test]
    fn byte_order_mark_is_accepted() {
        let text = format!("\u{feff}{}", citygml2(&format!(
            "<core:cityObjectMember><bldg:Building gml:id=\"b\"><bldg:lod1MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod1MultiSurface></bldg:Building></core:cityObjectMember>",
            square("p", 0.0)
        )));
        let (m, _) = read_text("bom", "bom.gml", &text);
        assert_eq!(polygons(&m), 1);
        // and with an unknown extension the content decides
        let (m, _) = read_text("bom2", "bom.model", &text);
        assert_eq!(polygons(&m), 1);
    }
}

mod geometry {
    use super::*;

    fn building(id: &str, body: &str) -> String {
        format!("<core:cityObjectMember><bldg:Building gml:id=\"{id}\">{body}</bldg:Building></core:cityObjectMember>")
    }

    #[test]
    fn gml2_coordinates_and_citygml10_boundaries() {
        let text = r##"<?xml version="1.0"?>
<CityModel xmlns="http://www.opengis.net/citygml/1.0" xmlns:bldg="http://www.opengis.net/citygml/building/1.0" xmlns:gml="http://www.opengis.net/gml">
<cityObjectMember><bldg:Building gml:id="b1"><bldg:lod1MultiSurface><gml:MultiSurface><gml:surfaceMember>
<gml:Polygon gml:id="p1"><gml:outerBoundaryIs><gml:LinearRing><gml:coordinates decimal="," cs=";" ts=" ">0;0;5 10,5;0;5 10,5;10;5 0;0;5</gml:coordinates></gml:LinearRing></gml:outerBoundaryIs>
<gml:innerBoundaryIs><gml:LinearRing><gml:coordinates>1,1,5 2,1,5 2,2,5 1,1,5</gml:coordinates></gml:LinearRing></gml:innerBoundaryIs></gml:Polygon>
</gml:surfaceMember></gml:MultiSurface></bldg:lod1MultiSurface></bldg:Building></cityObjectMember></CityModel>"##;
        let (m, report) = read_text("gml2", "gml2.gml", text);
        let p = &m.objects[0].surfaces[0].polygons[0];
        assert_eq!(p.exterior.points.len(), 3);
        assert_eq!(p.exterior.points[1], glam::DVec3::new(10.5, 0.0, 5.0));
        assert_eq!(p.interiors.len(), 1);
        assert_eq!(m.header.unwrap().version, "1.0");
        assert!(errors(&report).is_empty());
    }

    #[test]
    fn orientable_surface_minus_reverses_rings() {
        let body = format!(
            "<bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember><gml:OrientableSurface orientation=\"-\"><gml:baseSurface>{}</gml:baseSurface></gml:OrientableSurface></gml:surfaceMember><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface>",
            square("flipped", 1.0),
            square("kept", 2.0)
        );
        let (m, _) = read_text("orient", "o.gml", &citygml2(&building("b", &body)));
        let polys = &m.objects[0].surfaces[0].polygons;
        let xy = |p: &skylit_read::Polygon| -> Vec<(f64, f64)> {
            p.exterior.points.iter().map(|q| (q.x, q.y)).collect()
        };
        assert_eq!(
            xy(&polys[0]),
            vec![(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)]
        );
        assert_eq!(
            xy(&polys[1]),
            vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
        );
    }

    #[test]
    fn shared_polygons_count_once_in_the_thematic_surface() {
        // the solid points at the roof; the wall points at a polygon the solid defines
        let body = format!(
            r##"<bldg:lod2Solid><gml:Solid><gml:exterior><gml:CompositeSurface>
<gml:surfaceMember xlink:href="#roof1"/><gml:surfaceMember>{}</gml:surfaceMember><gml:surfaceMember>{}</gml:surfaceMember>
</gml:CompositeSurface></gml:exterior><gml:interior><gml:CompositeSurface><gml:surfaceMember>{}</gml:surfaceMember></gml:CompositeSurface></gml:interior></gml:Solid></bldg:lod2Solid>
<bldg:boundedBy><bldg:RoofSurface gml:id="rs"><bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface></bldg:RoofSurface></bldg:boundedBy>
<bldg:boundedBy><bldg:WallSurface gml:id="ws"><bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember><gml:OrientableSurface orientation="-"><gml:baseSurface xlink:href="#wall1"/></gml:OrientableSurface></gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface></bldg:WallSurface></bldg:boundedBy>"##,
            square("wall1", 0.0),
            square("floor1", -1.0),
            square("innershell", 5.0),
            square("roof1", 3.0)
        );
        let (m, report) = read_text("dedup", "d.gml", &citygml2(&building("b", &body)));
        assert_eq!(polygons(&m), 3, "{:?}", m.objects[0].surfaces);
        let kind_of = |id: &str| {
            m.objects[0]
                .surfaces
                .iter()
                .find(|s| s.polygons.iter().any(|p| p.id.as_deref() == Some(id)))
                .map(|s| s.kind)
        };
        assert_eq!(kind_of("roof1"), Some(SurfaceType::Roof));
        assert_eq!(kind_of("wall1"), Some(SurfaceType::Wall));
        assert_eq!(kind_of("floor1"), Some(SurfaceType::Unclassified));
        assert_eq!(kind_of("innershell"), None);
        // the wall uses it reversed
        let wall = &m.objects[0]
            .surfaces
            .iter()
            .find(|s| s.kind == SurfaceType::Wall)
            .unwrap()
            .polygons[0];
        assert_eq!(wall.exterior.points[1], glam::DVec3::new(1.0, 1.0, 0.0));
        assert!(report.diagnostics.is_empty(), "{:?}", report.diagnostics);
    }

    #[test]
    fn xlink_to_a_thematic_surface_takes_its_polygons_once() {
        let body = format!(
            r##"<bldg:lod2Solid><gml:Solid><gml:exterior><gml:CompositeSurface><gml:surfaceMember xlink:href="#rs"/></gml:CompositeSurface></gml:exterior></gml:Solid></bldg:lod2Solid>
<bldg:boundedBy><bldg:RoofSurface gml:id="rs"><bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface></bldg:RoofSurface></bldg:boundedBy>"##,
            square("r1", 3.0),
            square("r2", 4.0)
        );
        let (m, report) = read_text("surface-ref", "s.gml", &citygml2(&building("b", &body)));
        assert_eq!(polygons(&m), 2);
        assert!(m.objects[0]
            .surfaces
            .iter()
            .all(|s| s.kind == SurfaceType::Roof));
        assert!(report.diagnostics.is_empty(), "{:?}", report.diagnostics);
    }

    #[test]
    fn xlinks_across_objects_forward_and_backward() {
        let first = building(
            "b1",
            &format!(
                "<bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember xlink:href=\"#later\"/><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface>",
                square("early", 1.0)
            ),
        );
        let second = building(
            "b2",
            &format!(
                "<bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember xlink:href=\"#early\"/><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface>",
                square("later", 2.0)
            ),
        );
        let (m, report) = read_text("cross", "c.gml", &citygml2(&format!("{first}{second}")));
        assert_eq!(m.objects.len(), 2);
        for o in &m.objects {
            let n: usize = o.surfaces.iter().map(|s| s.polygons.len()).sum();
            assert_eq!(n, 2, "{}", o.id);
        }
        assert!(report.diagnostics.is_empty(), "{:?}", report.diagnostics);
    }

    #[test]
    fn xlink_cycles_and_missing_targets_are_reported() {
        let body = r##"<bldg:lod2MultiSurface><gml:MultiSurface gml:id="a"><gml:surfaceMember xlink:href="#c"/></gml:MultiSurface></bldg:lod2MultiSurface>
<bldg:lod2Solid><gml:Solid><gml:exterior><gml:CompositeSurface gml:id="c"><gml:surfaceMember xlink:href="#a"/><gml:surfaceMember xlink:href="#nowhere"/></gml:CompositeSurface></gml:exterior></gml:Solid></bldg:lod2Solid>"##;
        let (m, report) = read_text("cycle", "c.gml", &citygml2(&building("b", body)));
        assert_eq!(m.objects.len(), 1);
        assert!(report.diagnostics.count_of("xlink-cycle") > 0);
        assert!(report.diagnostics.count_of("xlink-target-missing") > 0);
    }

    #[test]
    fn issue_14_11_text_that_is_no_utf8_is_reported_on_its_line() {
        let dir = temp_dir("not-utf8");
        let path = dir.join("u.gml");
        let mut text = citygml2("").into_bytes();
        let at = text.len() - "</core:CityModel>\n".len();
        text.splice(at..at, b"\n\n<gen:x>\xff\xfe</gen:x>\n".iter().copied());
        let line = 1 + text[..at].iter().filter(|&&b| b == b'\n').count() + 2;
        std::fs::write(&path, &text).unwrap();
        let mut model = CollectedModel::default();
        let err = read_path(&path, &ReadOptions::default(), &mut model)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(&format!("u.gml:{line}:")),
            "line {line}: {err}"
        );
    }

    #[test]
    fn issue_14_11_a_target_reached_on_two_branches_is_no_cycle() {
        // a -> b -> d and a -> c -> d: d is shared, nothing leads around
        let body = format!(
            r##"<bldg:lod2Solid><gml:Solid><gml:exterior><gml:CompositeSurface><gml:surfaceMember xlink:href="#a"/></gml:CompositeSurface></gml:exterior></gml:Solid></bldg:lod2Solid>
<bldg:lod2MultiSurface><gml:MultiSurface gml:id="a"><gml:surfaceMember xlink:href="#b"/><gml:surfaceMember xlink:href="#c"/></gml:MultiSurface></bldg:lod2MultiSurface>
<bldg:lod3MultiSurface><gml:MultiSurface gml:id="b"><gml:surfaceMember xlink:href="#d"/></gml:MultiSurface></bldg:lod3MultiSurface>
<bldg:lod4MultiSurface><gml:MultiSurface gml:id="c"><gml:surfaceMember xlink:href="#d"/></gml:MultiSurface></bldg:lod4MultiSurface>
<bldg:boundedBy><bldg:RoofSurface gml:id="rs"><bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface></bldg:RoofSurface></bldg:boundedBy>"##,
            square("d", 3.0)
        );
        let (m, report) = read_text("diamond", "d.gml", &citygml2(&building("b", &body)));
        assert_eq!(m.objects.len(), 1);
        assert_eq!(
            report.diagnostics.count_of("xlink-cycle"),
            0,
            "{:?}",
            report.diagnostics
        );
    }

    #[test]
    fn issue_14_11_a_cycle_named_many_times_is_one_warning() {
        // the cycle a -> c -> a, and 500 more references into it
        let many = r##"<gml:surfaceMember xlink:href="#a"/>"##.repeat(500);
        let body = format!(
            r##"<bldg:lod2MultiSurface><gml:MultiSurface gml:id="a"><gml:surfaceMember xlink:href="#c"/></gml:MultiSurface></bldg:lod2MultiSurface>
<bldg:lod2Solid><gml:Solid><gml:exterior><gml:CompositeSurface gml:id="c"><gml:surfaceMember xlink:href="#a"/></gml:CompositeSurface></gml:exterior></gml:Solid></bldg:lod2Solid>
<bldg:lod3MultiSurface><gml:MultiSurface>{many}</gml:MultiSurface></bldg:lod3MultiSurface>"##
        );
        let (_, report) = read_text("cycle-many", "c.gml", &citygml2(&building("b", &body)));
        assert_eq!(
            report.diagnostics.count_of("xlink-cycle"),
            1,
            "{:?}",
            report.diagnostics
        );
        let text = format!("{:?}", report.diagnostics);
        assert!(
            text.contains("(502 references of this object in all)"),
            "{text}"
        );
    }

    #[test]
    fn implicit_geometry_is_moved_to_world_coordinates() {
        let tree = |id: &str, x: f64, inline: bool| {
            let geometry = if inline {
                format!(
                    "<core:relativeGMLGeometry><gml:MultiSurface gml:id=\"tmpl\"><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></core:relativeGMLGeometry>",
                    square(&format!("{id}_p"), 0.0)
                )
            } else {
                "<core:relativeGMLGeometry xlink:href=\"#tmpl\"/>".to_string()
            };
            format!(
                "<core:cityObjectMember><veg:SolitaryVegetationObject gml:id=\"{id}\"><veg:lod2ImplicitRepresentation><core:ImplicitGeometry>\
                 <core:transformationMatrix>2 0 0 0 0 2 0 0 0 0 2 0 0 0 0 1</core:transformationMatrix>{geometry}\
                 <core:referencePoint><gml:Point><gml:pos srsDimension=\"3\">{x} 100 10</gml:pos></gml:Point></core:referencePoint>\
                 </core:ImplicitGeometry></veg:lod2ImplicitRepresentation></veg:SolitaryVegetationObject></core:cityObjectMember>"
            )
        };
        let text = citygml2(&format!(
            "{}{}",
            tree("t1", 0.0, true),
            tree("t2", 50.0, false)
        ))
        .replace(
            "xmlns:gen=",
            "xmlns:veg=\"http://www.opengis.net/citygml/vegetation/2.0\" xmlns:gen=",
        );
        let (m, report) = read_text("implicit", "i.gml", &text);
        assert_eq!(m.objects.len(), 2, "{:?}", report.diagnostics);
        let p1 = &m.objects[0].surfaces[0];
        let p2 = &m.objects[1].surfaces[0];
        assert_eq!(p1.kind, SurfaceType::Vegetation);
        assert_eq!(p1.lod, skylit_read::Lod::new(2));
        assert_eq!(
            p1.polygons[0].exterior.points[2],
            glam::DVec3::new(2.0, 102.0, 10.0)
        );
        assert_eq!(
            p2.polygons[0].exterior.points[2],
            glam::DVec3::new(52.0, 102.0, 10.0)
        );
        assert!(report.diagnostics.is_empty(), "{:?}", report.diagnostics);
    }

    #[test]
    fn other_themes_get_their_kinds_and_surface_types() {
        let ms = |lod: u8, id: &str| {
            format!(
                "<gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface>",
                square(id, lod as f64)
            )
        };
        let members = format!(
            r#"<core:cityObjectMember><tran:Road gml:id="road"><tran:trafficArea><tran:TrafficArea><tran:lod2MultiSurface>{}</tran:lod2MultiSurface></tran:TrafficArea></tran:trafficArea><tran:lod1MultiSurface>{}</tran:lod1MultiSurface></tran:Road></core:cityObjectMember>
<core:cityObjectMember><wtr:WaterBody gml:id="lake"><wtr:lod1MultiSurface>{}</wtr:lod1MultiSurface></wtr:WaterBody></core:cityObjectMember>
<core:cityObjectMember><veg:PlantCover gml:id="park"><veg:lod1MultiSurface>{}</veg:lod1MultiSurface></veg:PlantCover></core:cityObjectMember>
<core:cityObjectMember><brid:Bridge gml:id="bridge"><brid:consistsOfBridgePart><brid:BridgePart gml:id="bp"><brid:outerBridgeConstruction><brid:BridgeConstructionElement gml:id="bce"><brid:lod2Geometry>{}</brid:lod2Geometry></brid:BridgeConstructionElement></brid:outerBridgeConstruction></brid:BridgePart></brid:consistsOfBridgePart></brid:Bridge></core:cityObjectMember>
<core:cityObjectMember><frn:CityFurniture gml:id="bench"><frn:lod2Geometry>{}</frn:lod2Geometry></frn:CityFurniture></core:cityObjectMember>
<core:cityObjectMember><luse:LandUse gml:id="plot"><luse:lod1MultiSurface>{}</luse:lod1MultiSurface></luse:LandUse></core:cityObjectMember>
<core:cityObjectMember><gen:GenericCityObject gml:id="thing"><gen:lod1Geometry>{}</gen:lod1Geometry></gen:GenericCityObject></core:cityObjectMember>
<core:cityObjectMember><dem:ReliefFeature gml:id="relief"><dem:lod>2</dem:lod><dem:reliefComponent><dem:MassPointRelief gml:id="mp"/></dem:reliefComponent></dem:ReliefFeature></core:cityObjectMember>
<core:cityObjectMember><grp:CityObjectGroup gml:id="group"/></core:cityObjectMember>"#,
            ms(2, "ta"),
            ms(1, "road1"),
            ms(1, "water"),
            ms(1, "veg"),
            ms(2, "bce_p"),
            ms(2, "bench_p"),
            ms(1, "plot_p"),
            ms(1, "thing_p")
        );
        let text = citygml2(&members).replace(
            "xmlns:gen=",
            "xmlns:tran=\"http://www.opengis.net/citygml/transportation/2.0\" xmlns:wtr=\"http://www.opengis.net/citygml/waterbody/2.0\" xmlns:veg=\"http://www.opengis.net/citygml/vegetation/2.0\" xmlns:brid=\"http://www.opengis.net/citygml/bridge/2.0\" xmlns:frn=\"http://www.opengis.net/citygml/cityfurniture/2.0\" xmlns:luse=\"http://www.opengis.net/citygml/landuse/2.0\" xmlns:dem=\"http://www.opengis.net/citygml/relief/2.0\" xmlns:grp=\"http://www.opengis.net/citygml/cityobjectgroup/2.0\" xmlns:gen=",
        );
        let (m, report) = read_text("themes", "t.gml", &text);
        let summary: Vec<(String, String, Option<String>, Vec<SurfaceType>)> = m
            .objects
            .iter()
            .map(|o| {
                (
                    o.id.clone(),
                    o.kind.clone(),
                    o.parent.clone(),
                    o.surfaces.iter().map(|s| s.kind).collect(),
                )
            })
            .collect();
        let expect = |id: &str, kind: &str, parent: Option<&str>, types: &[SurfaceType]| {
            let found = summary
                .iter()
                .find(|s| s.0 == id)
                .unwrap_or_else(|| panic!("{id} missing: {summary:?}"));
            assert_eq!(
                (found.1.as_str(), found.2.as_deref(), found.3.as_slice()),
                (kind, parent, types),
                "{id}"
            );
        };
        expect("road", "Road", None, &[SurfaceType::Traffic]);
        expect("lake", "WaterBody", None, &[SurfaceType::Water]);
        expect("park", "PlantCover", None, &[SurfaceType::Vegetation]);
        expect(
            "bce",
            "BridgeConstructionElement",
            Some("bp"),
            &[SurfaceType::Unclassified],
        );
        expect("bp", "BridgePart", Some("bridge"), &[]);
        expect("bridge", "Bridge", None, &[]);
        expect("bench", "CityFurniture", None, &[SurfaceType::Unclassified]);
        expect("plot", "LandUse", None, &[SurfaceType::Unclassified]);
        expect(
            "thing",
            "GenericCityObject",
            None,
            &[SurfaceType::Unclassified],
        );
        expect("relief", "ReliefFeature", None, &[]);
        assert_eq!(report.diagnostics.count_of("relief-component-skipped"), 1);
        assert_eq!(report.diagnostics.count_of("unknown-object-skipped"), 1);
        // the road's highest LoD is its traffic area
        let road = m.objects.iter().find(|o| o.id == "road").unwrap();
        assert_eq!(
            road.lods_present,
            vec![skylit_read::Lod::new(1), skylit_read::Lod::new(2)]
        );
    }

    #[test]
    fn lod_choice_keeps_one_lod() {
        let Some(p) =
            data("plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml")
        else {
            return;
        };
        let options = ReadOptions {
            lod: LodChoice::Exact(skylit_read::Lod::new(1)),
            theme: None,
            ..ReadOptions::default()
        };
        let (m, _) = read_with(&p, &options);
        assert!(m
            .objects
            .iter()
            .flat_map(|o| &o.surfaces)
            .all(|s| s.lod == skylit_read::Lod::new(1)));
        assert!(m
            .objects
            .iter()
            .any(|o| o.lods_present.contains(&skylit_read::Lod::new(2))));
    }
}

mod appearance {
    use super::*;

    fn textured_model(image: &str, appearance_first: bool) -> String {
        let appearance = format!(
            r##"<app:appearanceMember><app:Appearance><app:theme>summer</app:theme>
<app:surfaceDataMember><app:X3DMaterial><app:diffuseColor>1 0 0</app:diffuseColor><app:transparency>0.25</app:transparency><app:target>#ws</app:target></app:X3DMaterial></app:surfaceDataMember>
<app:surfaceDataMember><app:ParameterizedTexture><app:imageURI>{image}</app:imageURI>
<app:target uri="#roof"><app:TexCoordList><app:textureCoordinates ring="#roof_r">0 0 1 0 1 1 0 1 0 0</app:textureCoordinates></app:TexCoordList></app:target>
<app:target uri="#bad"><app:TexCoordList><app:textureCoordinates ring="#bad_r">0 0 1 0</app:textureCoordinates></app:TexCoordList></app:target>
<app:target uri="#gen"><app:TexCoordGen><app:worldToTexture>0.5 0 0 0 0 0.5 0 0 0 0 0 1</app:worldToTexture></app:TexCoordGen></app:target>
</app:ParameterizedTexture></app:surfaceDataMember></app:Appearance></app:appearanceMember>
<app:appearanceMember><app:Appearance><app:theme>winter</app:theme><app:surfaceDataMember><app:X3DMaterial><app:target>#roof</app:target></app:X3DMaterial></app:surfaceDataMember></app:Appearance></app:appearanceMember>"##
        );
        let building = format!(
            r##"<core:cityObjectMember><bldg:Building gml:id="b">
<bldg:boundedBy><bldg:RoofSurface><bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember><gml:surfaceMember>{}</gml:surfaceMember><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface></bldg:RoofSurface></bldg:boundedBy>
<bldg:boundedBy><bldg:WallSurface gml:id="ws"><bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod2MultiSurface></bldg:WallSurface></bldg:boundedBy>
</bldg:Building></core:cityObjectMember>"##,
            square("roof", 3.0),
            square("bad", 3.0),
            square("gen", 3.0),
            square("w1", 0.0),
            square("w2", 1.0)
        );
        if appearance_first {
            citygml2(&format!("{appearance}{building}"))
        } else {
            citygml2(&format!("{building}{appearance}"))
        }
    }

    #[test]
    fn appearance_before_objects_is_applied_on_the_polygons() {
        let dir = temp_dir("app-before");
        std::fs::create_dir_all(dir.join("tex")).unwrap();
        std::fs::write(dir.join("tex/roof.jpg"), b"not really a jpeg").unwrap();
        let path = dir.join("a.gml");
        std::fs::write(&path, textured_model("tex/roof.jpg", true)).unwrap();
        let (m, report) = read(&path);
        assert_eq!(
            report.themes,
            vec!["summer".to_string(), "winter".to_string()]
        );
        assert_eq!(m.materials.len(), 1, "only the first theme is applied");
        assert_eq!(m.materials[0].diffuse, [1.0, 0.0, 0.0]);
        assert_eq!(m.textures.len(), 1);
        assert_eq!(m.textures[0].status, TextureStatus::Found);
        let poly = |id: &str| {
            m.objects[0]
                .surfaces
                .iter()
                .flat_map(|s| &s.polygons)
                .find(|p| p.id.as_deref() == Some(id))
                .unwrap()
                .clone()
        };
        assert_eq!(poly("roof").texture, Some(0));
        assert_eq!(poly("roof").exterior.uv.as_ref().unwrap().len(), 4);
        assert_eq!(poly("bad").texture, None);
        assert_eq!(report.diagnostics.count_of("texcoords-count-mismatch"), 1);
        let gen = poly("gen");
        assert_eq!(gen.texture, Some(0));
        assert_eq!(gen.exterior.uv.as_ref().unwrap()[2], [0.5, 0.5]);
        assert_eq!(poly("w1").material, Some(0));
        assert_eq!(poly("w2").material, Some(0));
        assert!(m.late.is_empty());
    }

    #[test]
    fn appearance_after_objects_is_late() {
        let (m, report) = read_text("app-after", "a.gml", &textured_model("tex/roof.jpg", false));
        assert!(m.objects[0]
            .surfaces
            .iter()
            .flat_map(|s| &s.polygons)
            .all(|p| p.material.is_none()));
        assert!(m.late.iter().any(|l| matches!(l, skylit_read::LateAppearance::Material { target, material: 0 } if target == "ws")));
        assert!(m.late.iter().any(
            |l| matches!(l, skylit_read::LateAppearance::TexCoords { polygon, ring, uv, .. }
            if polygon == "roof" && ring == "roof_r" && uv.len() == 4)
        ));
        assert_eq!(m.textures[0].status, TextureStatus::Missing);
        assert_eq!(report.diagnostics.count_of("texture-missing"), 1);
    }

    #[test]
    fn appearance_inside_the_object_is_applied_before_it_is_handed_on() {
        let text = textured_model("tex/roof.jpg", false)
            .replace("<app:appearanceMember>", "")
            .replace("</app:appearanceMember>", "");
        // move both appearances into the building
        let start = text.find("<app:Appearance>").unwrap();
        let end = text.rfind("</app:Appearance>").unwrap() + "</app:Appearance>".len();
        let appearances = text[start..end]
            .replace("<app:Appearance>", "<app:appearance><app:Appearance>")
            .replace("</app:Appearance>", "</app:Appearance></app:appearance>");
        let mut text = format!("{}{}", &text[..start], &text[end..]);
        let at = text.find("<bldg:boundedBy>").unwrap();
        text.insert_str(at, &appearances);
        let (m, report) = read_text("app-inside", "a.gml", &text);
        assert!(m.late.is_empty());
        let polys: Vec<_> = m.objects[0]
            .surfaces
            .iter()
            .flat_map(|s| &s.polygons)
            .collect();
        assert!(polys.iter().any(|p| p.texture == Some(0)));
        assert!(polys.iter().any(|p| p.material == Some(0)));
        assert_eq!(report.diagnostics.count_of("appearance-target-missing"), 0);
    }

    #[test]
    fn citygml30_texture_associations_and_material_targets() {
        let text = format!(
            r##"<CityModel xmlns="http://www.opengis.net/citygml/3.0" xmlns:bldg="http://www.opengis.net/citygml/building/3.0" xmlns:con="http://www.opengis.net/citygml/construction/3.0" xmlns:app="http://www.opengis.net/citygml/appearance/3.0" xmlns:gml="http://www.opengis.net/gml/3.2" xmlns:xlink="http://www.w3.org/1999/xlink">
<appearanceMember><app:Appearance><app:theme>t</app:theme>
<app:surfaceData><app:X3DMaterial><app:diffuseColor>0 1 0</app:diffuseColor><app:target xlink:href="#w"/></app:X3DMaterial></app:surfaceData>
<app:surfaceData><app:ParameterizedTexture><app:imageURI>a.jpg</app:imageURI><app:textureParameterization><app:TextureAssociation><app:target xlink:href="#r"/>
<app:textureParameterization><app:TexCoordList><app:textureCoordinates>0 0 1 0 1 1 0 1 0 0</app:textureCoordinates><app:ring xlink:href="#r_r"/></app:TexCoordList></app:textureParameterization>
</app:TextureAssociation></app:textureParameterization></app:ParameterizedTexture></app:surfaceData></app:Appearance></appearanceMember>
<cityObjectMember><bldg:Building gml:id="b">
<boundary><con:RoofSurface><lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></lod2MultiSurface></con:RoofSurface></boundary>
<boundary><con:WallSurface><lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></lod2MultiSurface></con:WallSurface></boundary>
</bldg:Building></cityObjectMember></CityModel>"##,
            square("r", 3.0),
            square("w", 0.0)
        );
        let (m, report) = read_text("app30", "a.gml", &text);
        assert_eq!(report.themes, vec!["t".to_string()]);
        let polys: Vec<_> = m.objects[0]
            .surfaces
            .iter()
            .flat_map(|s| &s.polygons)
            .collect();
        let roof = polys.iter().find(|p| p.id.as_deref() == Some("r")).unwrap();
        let wall = polys.iter().find(|p| p.id.as_deref() == Some("w")).unwrap();
        assert_eq!(roof.texture, Some(0));
        assert_eq!(roof.exterior.uv.as_ref().map(|u| u.len()), Some(4));
        assert_eq!(wall.material, Some(0));
        assert_eq!(m.materials[0].diffuse, [0.0, 1.0, 0.0]);
    }

    #[test]
    fn theme_option_picks_the_theme() {
        let dir = temp_dir("app-theme");
        let path = dir.join("a.gml");
        std::fs::write(&path, textured_model("tex/roof.jpg", true)).unwrap();
        let options = ReadOptions {
            theme: Some("winter".into()),
            ..ReadOptions::default()
        };
        let (m, _) = read_with(&path, &options);
        assert_eq!(m.materials.len(), 1);
        assert_eq!(m.materials[0].theme, "winter");
        assert!(m.textures.is_empty());
    }

    #[test]
    fn texture_paths_outside_the_folder_are_refused() {
        for uri in [
            "../x.jpg",
            "/etc/passwd",
            "file:///etc/passwd",
            "http://example.org/a.jpg",
        ] {
            let (m, report) = read_text("app-refused", "a.gml", &textured_model(uri, true));
            assert_eq!(m.textures.len(), 1);
            assert_eq!(m.textures[0].status, TextureStatus::Refused, "{uri}");
            assert_eq!(m.textures[0].location, None);
            let d = &report.diagnostics;
            assert_eq!(d.count_of("texture-refused"), 1, "{uri}");
            let (_, s) = d.kinds().find(|(k, _)| *k == "texture-refused").unwrap();
            assert!(s.examples[0].message.contains(uri));
        }
    }
}

mod hostile {
    use super::*;

    fn small_model() -> Option<Vec<u8>> {
        data("sig3d_building_examples_citygml20_30/CityGMLv2/Building_LOD3-EPSG25832.gml")
            .map(|p| std::fs::read(p).unwrap())
    }

    /// Reads bytes as a file; any outcome but a panic is fine.
    fn read_bytes(dir: &Path, bytes: &[u8]) -> Result<(CollectedModel, ReadReport), ReadError> {
        let path = dir.join("h.gml");
        std::fs::write(&path, bytes).unwrap();
        let mut m = CollectedModel::default();
        read_path(&path, &ReadOptions::default(), &mut m).map(|r| (m, r))
    }

    #[test]
    fn malformed_xml_names_line_and_column() {
        let text = "<?xml version=\"1.0\"?>\n<core:CityModel xmlns:core=\"http://www.opengis.net/citygml/2.0\">\n  <core:cityObjectMember>\n  </core:wrong>\n</core:CityModel>\n";
        let dir = temp_dir("malformed");
        match read_bytes(&dir, text.as_bytes()) {
            Err(ReadError::Malformed {
                line,
                column,
                file,
                message,
            }) => {
                assert_eq!((line, column), (4, 3), "{message}");
                assert!(file.to_string_lossy().ends_with("h.gml"));
            }
            other => panic!(
                "expected Malformed, got {:?}",
                other.map(|(m, _)| m.objects.len())
            ),
        }
    }

    #[test]
    fn a_broken_object_after_good_ones_is_skipped() {
        let good = |id: &str| {
            format!(
            "<core:cityObjectMember><bldg:Building gml:id=\"{id}\"><bldg:lod1MultiSurface><gml:MultiSurface><gml:surfaceMember>{}</gml:surfaceMember></gml:MultiSurface></bldg:lod1MultiSurface></bldg:Building></core:cityObjectMember>\n",
            square(&format!("{id}_p"), 0.0)
        )
        };
        let broken = "<core:cityObjectMember><bldg:Building gml:id=\"broken\"><bldg:lod1MultiSurface><gml:MultiSurface></bldg:lod1MultiSurface></bldg:Building></core:cityObjectMember>\n";
        let nan = "<core:cityObjectMember><bldg:Building gml:id=\"nan\"><bldg:lod1MultiSurface><gml:MultiSurface><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList>0 0 0 1 NaN 0 1 1 0 0 0 0</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember></gml:MultiSurface></bldg:lod1MultiSurface></bldg:Building></core:cityObjectMember>\n";
        let text = citygml2(&format!("{}{broken}{nan}{}", good("a"), good("b")));
        let (m, report) = read_text("broken", "b.gml", &text);
        let ids: Vec<&str> = m.objects.iter().map(|o| o.id.as_str()).collect();
        assert_eq!(ids, ["a", "nan", "b"]);
        assert_eq!(report.diagnostics.count_of("object-malformed"), 1);
        assert_eq!(report.diagnostics.count_of("ring-bad-coordinates"), 1);
        let (_, s) = report
            .diagnostics
            .kinds()
            .find(|(k, _)| *k == "object-malformed")
            .unwrap();
        assert_eq!(s.examples[0].object.as_deref(), Some("broken"));
        assert!(s.examples[0].line.is_some());
    }

    #[test]
    fn entities_are_never_expanded() {
        let bomb = r#"<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;"><!ENTITY lol9 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
<!ENTITY ext SYSTEM "file:///etc/passwd">]>"#;
        let body = citygml2(
            "<core:cityObjectMember><bldg:Building gml:id=\"b\"><gml:name>&lol9;&ext;</gml:name><bldg:lod1MultiSurface><gml:MultiSurface><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList>0 0 0 1 0 0 &lol9; 1 1 0 0 0 0</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember><gml:surfaceMember>&#x3C;</gml:surfaceMember></gml:MultiSurface></bldg:lod1MultiSurface></bldg:Building></core:cityObjectMember>",
        );
        let text = body.replacen("<?xml version=\"1.0\" encoding=\"UTF-8\"?>", bomb, 1);
        let (m, report) = read_text("bomb", "bomb.gml", &text);
        assert_eq!(m.objects.len(), 1);
        assert!(report.diagnostics.count_of("xml-unknown-entity") >= 1);
        assert_eq!(report.diagnostics.count_of("dtd-entities-ignored"), 1);
        assert!(report.bytes < 10_000);
    }

    fn nested(depth: usize) -> String {
        let mut text = String::from("<core:CityModel xmlns:core=\"http://www.opengis.net/citygml/2.0\" xmlns:bldg=\"http://www.opengis.net/citygml/building/2.0\"><core:cityObjectMember><bldg:Building gml:id=\"b\">");
        text.push_str(&"<bldg:x>".repeat(depth));
        text.push_str(&"</bldg:x>".repeat(depth));
        text.push_str("</bldg:Building></core:cityObjectMember></core:CityModel>");
        text
    }

    #[test]
    fn deep_nesting_neither_overflows_nor_hangs() {
        // deeper than the reader follows: skipped with a diagnostic
        let (m, report) = read_text("deep", "deep.gml", &nested(10_000));
        assert_eq!(m.objects.len(), 1);
        assert_eq!(report.diagnostics.count_of("nesting-too-deep"), 1);
        let (m, report) = read_text("deeper", "deeper.gml", &nested(100_000));
        assert_eq!(m.objects.len(), 1);
        assert_eq!(report.diagnostics.count_of("nesting-too-deep"), 1);
    }

    #[test]
    fn truncated_files_never_panic() {
        let Some(bytes) = small_model() else { return };
        let dir = temp_dir("truncated");
        let mut ok = 0;
        for cut in (0..bytes.len()).step_by(97) {
            if let Ok((m, report)) = read_bytes(&dir, &bytes[..cut]) {
                ok += 1;
                // a cut file either ends inside an element or lost its last objects
                assert!(m.objects.len() <= 3);
                let _ = report;
            }
        }
        assert!(ok > 0);
    }

    #[test]
    fn flipped_bytes_never_panic() {
        let sources: Vec<Vec<u8>> = [
            "sig3d_building_examples_citygml20_30/CityGMLv2/Building_LOD3-EPSG25832.gml",
            "plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml",
            "ogc_citygml30_buildings/BuildingUnits_Storeys_xlink.gml",
        ]
        .iter()
        .filter_map(|r| data(r).map(|p| std::fs::read(p).unwrap()))
        .collect();
        let dir = temp_dir("flipped");
        // a fixed-seed xorshift: the same flips every run
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for src in &sources {
            for _ in 0..25 {
                let mut bytes = src.clone();
                for _ in 0..8 {
                    let i = (next() % bytes.len() as u64) as usize;
                    bytes[i] = (next() & 0xff) as u8;
                }
                let _ = read_bytes(&dir, &bytes);
            }
        }
    }
}

mod dispatch {
    use super::*;
    use std::io::Write;

    fn gzip(src: &Path, dst: &Path) {
        let mut enc = flate2::write::GzEncoder::new(
            std::fs::File::create(dst).unwrap(),
            flate2::Compression::fast(),
        );
        enc.write_all(&std::fs::read(src).unwrap()).unwrap();
        enc.finish().unwrap();
    }

    #[test]
    fn json_and_jsonl_by_extension_gzip_or_content() {
        let (Some(doc), Some(seq)) = (
            data("cityjsonseq_v2.0_3dbag/3dbag_b2.city.json"),
            data("cityjsonseq_v2.0_3dbag/3dbag_b2.city.jsonl"),
        ) else {
            return;
        };
        let (plain_doc, _) = read(&doc);
        let (plain_seq, _) = read(&seq);
        assert_eq!(
            plain_doc.header.as_ref().unwrap().format,
            skylit_read::Format::CityJson
        );
        assert_eq!(
            plain_seq.header.as_ref().unwrap().format,
            skylit_read::Format::CityJsonSeq
        );
        let dir = temp_dir("dispatch");
        for (src, name, format) in [
            (&doc, "a.city.json.gz", skylit_read::Format::CityJson),
            (&seq, "a.city.jsonl.gz", skylit_read::Format::CityJsonSeq),
        ] {
            let p = dir.join(name);
            gzip(src, &p);
            let (m, _) = read(&p);
            assert_eq!(m.header.unwrap().format, format, "{name}");
            assert_eq!(m.objects.len(), plain_doc.objects.len(), "{name}");
        }
        // unknown extensions: '{' means JSON, a second object line means a sequence
        for (src, name, format) in [
            (&doc, "a.model", skylit_read::Format::CityJson),
            (&seq, "b.model", skylit_read::Format::CityJsonSeq),
        ] {
            let p = dir.join(name);
            std::fs::copy(src, &p).unwrap();
            assert_eq!(read(&p).0.header.unwrap().format, format, "{name}");
        }
        let junk = dir.join("junk.model");
        std::fs::write(&junk, "hello").unwrap();
        let mut m = CollectedModel::default();
        assert!(matches!(
            read_path(&junk, &ReadOptions::default(), &mut m),
            Err(ReadError::UnknownFormat { .. })
        ));
    }

    #[test]
    fn xml_without_citygml_is_not_a_city_model() {
        let dir = temp_dir("not-citygml");
        let p = dir.join("x.xml");
        std::fs::write(&p, "<html><body>hi</body></html>").unwrap();
        let mut m = CollectedModel::default();
        assert!(matches!(
            read_path(&p, &ReadOptions::default(), &mut m),
            Err(ReadError::UnknownFormat { .. })
        ));
    }
}
