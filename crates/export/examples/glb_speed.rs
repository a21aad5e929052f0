//! Encodes a synthetic city (a grid of boxes, one feature each, one light-map
//! page) and prints how long encoding and writing take.
//!
//!     cargo run --release -p skylit-export --example glb_speed -- [BOXES] [OUT_DIR]
//!
//! Also a small example of filling an [`ExportModel`] by hand.

use std::collections::BTreeMap;
use std::time::Instant;

use skylit_export::*;

fn main() -> Result<(), ExportError> {
    let mut args = std::env::args().skip(1);
    let boxes: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(10_000);
    let out_dir = args.next().unwrap_or_else(|| "out".into());

    // a grid of 10 m boxes, 15 m apart; five faces each (no floor)
    let side = (boxes as f64).sqrt().ceil() as usize;
    let mut p = Primitive {
        uv0: Some(Vec::new()),
        feature_ids: Some(Vec::new()),
        ..Default::default()
    };
    for b in 0..boxes {
        let (x0, y0) = ((b % side) as f32 * 15.0, (b / side) as f32 * 15.0);
        let h = 8.0 + (b % 7) as f32 * 3.0;
        let faces: [([f32; 3], [f32; 3], [f32; 3]); 5] = [
            ([x0, y0, h], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0]),
            ([x0, y0, 0.0], [10.0, 0.0, 0.0], [0.0, 0.0, h]),
            (
                [x0 + 10.0, y0 + 10.0, 0.0],
                [-10.0, 0.0, 0.0],
                [0.0, 0.0, h],
            ),
            ([x0, y0 + 10.0, 0.0], [0.0, -10.0, 0.0], [0.0, 0.0, h]),
            ([x0 + 10.0, y0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, h]),
        ];
        for (o, u, v) in faces {
            let base = p.positions_local.len() as u32;
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            for (s, t) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
                p.positions_local
                    .push([0, 1, 2].map(|k| o[k] + s * u[k] + t * v[k]));
                p.normals_local.push(n.map(|c| c / len));
                p.uv0.as_mut().unwrap().push([s, 1.0 - t]);
                p.feature_ids.as_mut().unwrap().push(b as u32);
            }
            p.indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
        }
    }
    let triangles = p.indices.len() / 3;

    // one 1024 x 1024 light-map page
    let values: Vec<f32> = (0..1024 * 1024)
        .map(|i| (i % 1024) as f32 / 1023.0)
        .collect();
    let page = GreyImage {
        width: 1024,
        height: 1024,
        values: &values,
    };
    let start = Instant::now();
    let light_map = ImageDef::grey_png("page 0", page, PngDepth::Eight, Some("page0.png".into()))?;
    let png_s = start.elapsed().as_secs_f64();

    let model = ExportModel {
        name: "synthetic city".into(),
        origin: [390_000.0, 5_819_000.0, 35.0],
        crs_name: "EPSG:25833".into(),
        epsg: Some(25833),
        primitives: vec![p],
        materials: vec![MaterialDef::untextured("plain", [0.8; 4], Some(0))],
        images: vec![light_map],
        features: (0..boxes)
            .map(|b| Feature {
                id: format!("BLDG_{b:06}"),
                kind: "Building".into(),
                sky_view: None,
            })
            .collect(),
        generator: Generator::skylit_export(),
        info: BTreeMap::new(),
    };

    let start = Instant::now();
    let glb = encode_glb(&model)?;
    let encode_s = start.elapsed().as_secs_f64();
    std::fs::create_dir_all(&out_dir).map_err(|source| ExportError::Io {
        path: out_dir.clone().into(),
        source,
    })?;
    let start = Instant::now();
    write_glb(out_dir.as_ref(), "synthetic.glb", &model)?;
    let write_s = start.elapsed().as_secs_f64();

    println!(
        "{boxes} boxes, {triangles} triangles: PNG 1024^2 {png_s:.3} s, encode {encode_s:.3} s, \
         encode + write {write_s:.3} s, GLB {:.1} MB in {out_dir}/synthetic.glb",
        glb.len() as f64 / 1e6
    );
    Ok(())
}
